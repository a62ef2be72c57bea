//! The `svasim` binary: parse the command line, run, print the error chain once.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    keep_freed_memory();
    end_quietly_on_a_closed_pipe();
    let cli = match svasim::cmd::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(e),
    };
    if let Err(e) = svasim::util::interrupt::install() {
        eprintln!("warning: cannot take over SIGINT and SIGTERM ({e}): an interrupted run may leave hidden temporary files");
    }
    match svasim::cmd::main(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", svasim::cmd::common::error_line(&e));
            if svasim::util::interrupt::requested() {
                ExitCode::from(svasim::util::interrupt::EXIT_INTERRUPTED)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

/// A usage error is reported as every other bad input is, on one line (`error: ` and
/// clap's reason, with the argument and the offending value), exit status 2; clap's own
/// rendering adds a blank line, a usage line and a pointer to `--help`. `--help` and
/// `--version`, and a command given without its arguments (which shows the help), keep
/// clap's text, which needs its lines.
fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => e.exit(),
        _ => {
            let text = e.render().to_string();
            let line: Vec<&str> = text
                .lines()
                .map(str::trim)
                .filter(|l| {
                    !l.is_empty()
                        && !l.starts_with("For more information")
                        && !l.starts_with("Usage:")
                })
                .collect();
            eprintln!("{}", line.join(" "));
            ExitCode::from(2)
        }
    }
}

/// Lets glibc's allocator keep freed memory for reuse instead of handing it back to the
/// kernel. rerun's encoder allocates and frees several buffers the size of a chunk for
/// every chunk it writes; with glibc's defaults each came from a fresh `mmap` or a trimmed
/// heap and was faulted in page by page again: 8 200 page faults and about 10 ms of CPU in
/// a 10 s run of the 4-joint arm logged at every step (3 400 faults with this). Memory
/// stays bounded: what is kept is what the largest chunk needed.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; called first thing in `main`, before
    // any other thread exists. A refused setting (return 0) leaves glibc's default.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 128 << 20);
    }
}

/// A reader that closes standard output early (`svasim check … | head -1`) ends the process
/// as it ends `cat`: by SIGPIPE, exit status 141, silently. Rust ignores SIGPIPE, which
/// makes every later `println!` panic ("failed printing to stdout"). Every command prints
/// its results after its files are complete (renamed into place), so nothing half-written
/// is left when the pipe closes.
fn end_quietly_on_a_closed_pipe() {
    #[cfg(unix)]
    // SAFETY: restores the default disposition of one signal, first thing in `main`,
    // before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
