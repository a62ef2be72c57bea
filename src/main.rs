//! The `svasim` binary: parse the command line, run, print the error chain once.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    keep_freed_memory();
    let cli = match svasim::cmd::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(e),
    };
    match svasim::cmd::main(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", error_line(&e));
            ExitCode::FAILURE
        }
    }
}

/// A bad value of an argument (a list element, a driver, a mode) is reported as every other
/// bad input is, on one line naming the argument and the reason; clap's own rendering adds a
/// blank line and a pointer to `--help`. Other usage errors (a missing argument, `--help`)
/// keep clap's text, which needs its lines. Usage errors exit with 2.
fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::ValueValidation | ErrorKind::InvalidValue => {
            let text = e.render().to_string();
            let line: Vec<&str> = text
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty() && !l.starts_with("For more information"))
                .collect();
            eprintln!("{}", line.join(" "));
            ExitCode::from(2)
        }
        _ => e.exit(),
    }
}

/// The error and its causes on one line, each cause once: many errors already say their
/// cause in their own message, and `{:#}` would repeat it.
fn error_line(e: &anyhow::Error) -> String {
    let mut line = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !line.contains(&c) {
            line.push_str(": ");
            line.push_str(&c);
        }
    }
    line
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
