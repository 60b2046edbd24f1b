//! LAMMPS (`pair_style granular`, package GRANULAR): generator, runner and parser.
//!
//! The law is `hertz/material` (F_n = (4/3) E* sqrt(R* delta) delta) with `tangential
//! mindlin/force` (incremental tangential force, k_t = alpha 8 G* a) and no damping. Every strained
//! run restarts from the data file, loads the tangential springs by moving the grains with the
//! affine velocity field (`fix nve/noforce` + `fix deform ... remap v`), measures with `run 0`,
//! relaxes at fixed cell (FIRE when the law has no tangential force, damped dynamics otherwise)
//! and measures again. Each state's contacts are dumped with full precision and the symmetric
//! Love-Weber stress is formed here from them (LAMMPS' own virial is kept as a cross-check).

pub mod bench;
pub mod deform;
pub mod input;
pub mod law;
pub mod output;
mod parse;
pub mod prepare;

use super::{Job, Names, ReferenceCode, TestSpec};
use crate::compare::ModuliResult;
use crate::io::{InputError, Packing};
use crate::measure::survey::survey;
use anyhow::Context;
use deform::{restricted_form_error, Case};
use std::path::Path;
use std::process::Command;

/// The LAMMPS reference code.
pub struct Lammps;

/// Its names.
static NAMES: Names = Names::new("lammps", "lmp", "lammps");

/// The input's driver file.
pub const DRIVER: &str = "in.moduli";

/// Output files a run writes (removed when a directory is emitted again).
const OUTPUTS: [&str; 2] = ["results.txt", "log.lammps"];

impl ReferenceCode for Lammps {
    fn names(&self) -> &'static Names {
        &NAMES
    }

    fn emit(&self, job: &Job, dir: &Path) -> anyhow::Result<()> {
        let (packing, spec) = (job.packing, job.spec);
        if let Some(why) = restricted_form_error(packing.cell.matrix()) {
            return Err(InputError::field(
                &crate::io::packing::sidecar_path(job.packing_path),
                "h",
                why,
            )
            .into());
        }
        let source = job.source_name("packing");
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        for entry in std::fs::read_dir(dir)? {
            let name = entry?.file_name().to_string_lossy().into_owned();
            let stale = OUTPUTS.contains(&name.as_str())
                || (name.starts_with("contacts_") && name.ends_with(".txt"));
            if stale {
                std::fs::remove_file(dir.join(&name))?;
            }
        }
        let write = |name: &str, text: String| -> anyhow::Result<()> {
            crate::io::write_atomic(&dir.join(name), text.as_bytes())
                .with_context(|| format!("cannot write {}", dir.join(name).display()))
        };
        write(
            "packing.data",
            input::data_file(
                &planted_radii(packing, spec),
                &source,
                spec.material.density,
            ),
        )?;
        write("setup.lmp", input::setup_file(packing, spec))?;
        write("measure.lmp", input::measure_file())?;
        let overlap = survey(packing, &spec.material, spec.alpha).mean_overlap_ratio;
        for case in Case::all() {
            write(
                &format!("case_{}.lmp", case.name()),
                input::case_file(&case, packing, spec, overlap),
            )?;
        }
        write(DRIVER, input::driver_file(packing, &source, spec))?;
        write("README.md", input::readme(&source, spec))?;
        Ok(())
    }

    fn command(&self, _dir: &Path, launcher: &super::Launcher) -> Command {
        super::launch(self, Some(launcher), &["-in", DRIVER])
    }

    fn parse(&self, dir: &Path, job: &Job) -> anyhow::Result<ModuliResult> {
        parse::parse(self.name(), dir, job.packing, job.packing_path, job.spec)
    }
}

/// The packing the data file is written from: the packing itself, or with the planted fault
/// `radii-as-diameters` (`validate --plant`) its radii halved, as when the radius is written in
/// the diameter column.
fn planted_radii(packing: &Packing, spec: &TestSpec) -> Packing {
    let mut p = packing.clone();
    if spec.fault == Some(crate::spec::Fault::RadiiAsDiameters) {
        p.radius.iter_mut().for_each(|r| *r *= 0.5);
    }
    p
}
