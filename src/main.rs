//! The `crossdem` binary.

use clap::Parser;

fn main() {
    crossdem::memory::return_freed_blocks();
    let cli = match crossdem::cli::Cli::try_parse() {
        Ok(c) => c,
        Err(e) if !e.use_stderr() => e.exit(), // --help, --version: print and exit 0
        Err(e) => {
            eprintln!(
                "crossdem: error: {}",
                crossdem::cli::common::usage_error(&e)
            );
            std::process::exit(2);
        }
    };
    if let Err(e) = crossdem::cli::dispatch(cli) {
        eprintln!("crossdem: error: {e:#}");
        std::process::exit(crossdem::cli::common::exit_code(&e));
    }
}
