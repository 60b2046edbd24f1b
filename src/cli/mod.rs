//! The `crossdem` command line: one module per command.

pub mod bench_cmd;
pub mod codes_args;
pub mod codes_cmd;
pub mod common;
pub mod compare_cmd;
pub mod convert_cmd;
pub mod lattice_cmd;
pub mod moduli_cmd;
pub mod paper_cmd;
pub mod prepare_cmd;
pub mod progress;
pub mod speed_cmd;
pub mod strain_sweep_cmd;
pub mod stress_test_cmd;
pub mod validate_cmd;

use clap::{Parser, Subcommand};

/// crossdem: Hertz-Mindlin DEM engine and cross-validation harness (SI units, compression positive).
#[derive(Parser, Debug)]
#[command(name = "crossdem", version, about, long_about = None)]
pub struct Cli {
    /// The command to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run crossdem and the installed reference codes on one packing and compare every quantity.
    Validate(validate_cmd::ValidateArgs),
    /// The same scene in crossdem and each installed reference code: speed and peak memory.
    Bench(bench_cmd::BenchArgs),
    /// The paper's three small-strain tests (affine and relaxed) on a static packing: JSON on stdout.
    Moduli(moduli_cmd::ModuliArgs),
    /// Write a run directory for a reference code (LAMMPS, LIGGGHTS, YADE) for a packing's tests.
    Emit(codes_cmd::EmitArgs),
    /// Emit, run an installed reference code and print its results as crossdem.moduli.v1 JSON.
    Run(codes_cmd::RunArgs),
    /// Convert a packing between crossdem's CSV and the codes' files (LAMMPS data and dump, YADE
    /// text, extended XYZ).
    Convert(convert_cmd::ConvertArgs),
    /// Write a slightly compressed FCC crystal packing (a case with known answers).
    Fcc(lattice_cmd::FccArgs),
    /// Check crossdem.moduli.v1 results against a reference result; write reports and plots.
    Compare(compare_cmd::CompareArgs),
    /// Prepare a static frictionless packing at a target pressure (the paper's protocol).
    Prepare(prepare_cmd::PrepareArgs),
    /// The paper's whole study: packings, moduli, alpha scan, EMT, tables, figures, report.
    Paper(paper_cmd::PaperArgs),
    /// Wall time against the error of K and mu for crossdem (damped, FIRE, exact) and each code.
    SpeedVsError(speed_cmd::SpeedArgs),
    /// The hard-case suite: a table of case, verdict, accuracy reached and wall time.
    StressTest(stress_test_cmd::StressTestArgs),
    /// Every code's relaxed K and mu against the strain amplitude, beside the linear limit.
    StrainSweep(strain_sweep_cmd::StrainSweepArgs),
}

/// Run a parsed command line; the error's exit code is chosen by [`common::exit_code`].
pub fn dispatch(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Validate(a) => validate_cmd::validate(a),
        Command::Bench(a) => bench_cmd::bench(a),
        Command::Moduli(a) => moduli_cmd::moduli(a),
        Command::Emit(a) => codes_cmd::emit(a),
        Command::Run(a) => codes_cmd::run(a),
        Command::Convert(a) => convert_cmd::convert(a),
        Command::Fcc(a) => lattice_cmd::fcc(a),
        Command::Compare(a) => compare_cmd::compare(a),
        Command::Prepare(a) => prepare_cmd::run(a),
        Command::Paper(a) => paper_cmd::run(a),
        Command::StrainSweep(a) => strain_sweep_cmd::strain_sweep_cmd(a),
        Command::SpeedVsError(a) => speed_cmd::speed_vs_error(a),
        Command::StressTest(a) => stress_test_cmd::run(a),
    }
}
