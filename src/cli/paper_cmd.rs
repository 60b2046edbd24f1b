//! `crossdem paper`: the paper's whole study from a scene (`--quick`, `--full` or `--config`).

use crate::harness::paper::run_paper;
use crate::harness::paper_report::{write_figures, write_report};
use crate::harness::scene::Scene;
use crate::io::InputError;
use clap::Args;
use std::path::PathBuf;

/// `crossdem paper` flags.
#[derive(Args, Debug)]
pub struct PaperArgs {
    /// N = 1000, 0.1/1/10 MPa, alpha scan {0, 0.25, 0.5, 1} (the default).
    #[arg(long, conflicts_with_all = ["full", "config"])]
    pub quick: bool,
    /// N = 10^4, seven pressures 0.1 to 100 MPa, six alphas.
    #[arg(long, conflicts_with = "config")]
    pub full: bool,
    /// Scene TOML: any of the tables and keys --print-config shows, the rest at the --quick values.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output folder (a study found there is resumed).
    #[arg(long, default_value = "paper")]
    pub out: PathBuf,
    /// Seed of the random gas (overrides the scene's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Print the scene (the chosen preset, or the file merged over the --quick values, with --seed)
    /// as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
}

/// Run the study and write its outputs.
pub fn run(a: PaperArgs) -> anyhow::Result<()> {
    let mut scene = match (&a.config, a.full) {
        (Some(p), _) => Scene::read(p)?,
        (None, true) => Scene::full(),
        (None, false) => Scene::quick(),
    };
    if let Some(s) = a.seed {
        scene.study.seed = s;
    }
    if a.print_config {
        print!("{}", scene.to_toml());
        return Ok(());
    }
    scene
        .validate()
        .map_err(|(k, m)| InputError::field(std::path::Path::new("<scene>"), &k, m))?;
    let result = run_paper(&scene, &a.out, &super::progress::Bars::reporter())?;
    let figures = write_figures(&scene, &result, &a.out)?;
    write_report(&scene, &result, &figures, &a.out.join("report.md"))?;
    println!(
        "wrote {} (results.csv, alpha.csv, relaxation_*.csv, packings/, figures, report.md) in {:.1} s",
        a.out.display(),
        result.wall_s
    );
    Ok(())
}
