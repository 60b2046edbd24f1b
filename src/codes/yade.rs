//! Yade generator, runner and parser (in progress).

use super::{ReferenceCode, TestSpec};
use crate::compare::ModuliResult;
use crate::io::Packing;
use std::path::Path;
use std::process::Command;

/// Yade.
pub struct Yade;

impl ReferenceCode for Yade {
    fn name(&self) -> &'static str {
        "yade"
    }
    fn program(&self) -> &'static str {
        "yade"
    }
    fn apt_package(&self) -> &'static str {
        "yade"
    }
    fn emit(&self, _: &Packing, _: &Path, _: &TestSpec, _: &Path) -> anyhow::Result<()> {
        anyhow::bail!("the yade generator is not written yet")
    }
    fn command(&self, _: &Path, _: usize) -> Command {
        Command::new("yade")
    }
    fn parse(&self, _: &Path, _: &Packing, _: &Path, _: &TestSpec) -> anyhow::Result<ModuliResult> {
        anyhow::bail!("the yade parser is not written yet")
    }
}
