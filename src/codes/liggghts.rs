//! Liggghts generator, runner and parser (in progress).

use super::{ReferenceCode, TestSpec};
use crate::compare::ModuliResult;
use crate::io::Packing;
use std::path::Path;
use std::process::Command;

/// Liggghts.
pub struct Liggghts;

impl ReferenceCode for Liggghts {
    fn name(&self) -> &'static str {
        "liggghts"
    }
    fn program(&self) -> &'static str {
        "liggghts"
    }
    fn apt_package(&self) -> &'static str {
        "liggghts"
    }
    fn emit(&self, _: &Packing, _: &Path, _: &TestSpec, _: &Path) -> anyhow::Result<()> {
        anyhow::bail!("the liggghts generator is not written yet")
    }
    fn command(&self, _: &Path, _: usize) -> Command {
        Command::new("liggghts")
    }
    fn parse(&self, _: &Path, _: &Packing, _: &Path, _: &TestSpec) -> anyhow::Result<ModuliResult> {
        anyhow::bail!("the liggghts parser is not written yet")
    }
}
