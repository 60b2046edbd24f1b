//! `crossdem paper`: the paper's whole study from a scene (`--quick`, `--full` or `--config`).

use crate::harness::paper_2d::{write_figures_2d, write_report_2d, HEADLINE};
use crate::harness::paper_ensemble::run_ensemble;
use crate::harness::paper_experiment::read_experiment;
use crate::harness::paper_figures::write_study_figures;
use crate::harness::paper_report::write_study_report;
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
    /// 2: the study in 2D (with --quick or alone: N = 400 bidisperse disks, 1 to 1000 N/m, alpha
    /// scan {0, 0.5, 1} at 1 N/m; pressures and moduli in N/m).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(2..=3), conflicts_with_all = ["full", "config"])]
    pub dim: u8,
    /// Output folder (a study found there is resumed).
    #[arg(long, default_value = "paper")]
    pub out: PathBuf,
    /// Seed of the random gas (overrides the scene's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Prepare every pressure with K seeds (the --seed or scene's seed and the K - 1 after it),
    /// each seed's study in DIR/seed<S>/, their mean and standard error in results_ensemble.csv.
    #[arg(long, value_name = "K")]
    pub seeds: Option<u64>,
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
        (None, false) if a.dim == 2 => Scene::quick_2d(),
        (None, false) => Scene::quick(),
    };
    if let Some(s) = a.seed {
        scene.study.seed = s;
    }
    if let Some(k) = a.seeds {
        if k == 0 {
            return Err(InputError::flag("--seeds", "must be >= 1").into());
        }
        scene.study.seeds = (0..k).map(|i| scene.study.seed + i).collect();
    }
    if a.print_config {
        print!("{}", scene.to_toml());
        return Ok(());
    }
    scene
        .validate()
        .map_err(|(k, m)| InputError::field(std::path::Path::new("<scene>"), &k, m))?;
    let exp = match &scene.study.experiment {
        Some(f) => Some(read_experiment(f)?),
        None => None,
    };
    let _lock = crate::io::lock::lock_folder(&a.out)?;
    let e = run_ensemble(&scene, &a.out, &super::progress::Bars::reporter())?;
    let report = a.out.join("report.md");
    let (figures, headline) = if scene.grains.dim == 2 {
        let f = write_figures_2d(&scene, &e, &a.out)?;
        write_report_2d(&scene, &e, &f, &report)?;
        (f, HEADLINE)
    } else {
        let f = write_study_figures(&scene, &e, exp.as_ref(), &a.out)?;
        write_study_report(&scene, &e, exp.as_ref(), &f, &report)?;
        (f, "Headline numbers against the paper")
    };
    crate::compare::html::write_markdown(&report, &figures, headline, &a.out.join("report.html"))?;
    println!(
        "wrote {} ({}results_ensemble.csv, figures, report.md, report.html) in {:.1} s",
        a.out.display(),
        if e.seeds.len() > 1 {
            "seed*/ with each seed's study, "
        } else {
            "results.csv, alpha.csv, relaxation_*.csv, packings/, "
        },
        e.wall_s
    );
    Ok(())
}
