//! The `svasim` binary: parse the command line, run, print the error chain once.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = svasim::cli::Cli::parse();
    match svasim::cli::main(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
