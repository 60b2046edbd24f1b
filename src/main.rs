//! The `crossdem` binary.

use clap::Parser;

fn main() {
    let cli = crossdem::cli::Cli::parse();
    if let Err(e) = crossdem::cli::dispatch(cli) {
        eprintln!("crossdem: error: {e:#}");
        std::process::exit(crossdem::cli::common::exit_code(&e));
    }
}
