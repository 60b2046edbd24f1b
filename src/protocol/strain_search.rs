//! `--strain auto` for the moduli command: start from 1e-3 of the mean overlap ratio and halve the
//! strain while any contact opens, closes or slides in any run, down to a floor of
//! [`MAX_HALVINGS`] halvings. The strains tried, their contact events and the strain chosen are
//! reported in the result's `strain_search` extension.

use crate::compare::ModuliResult;
use crate::io::Packing;
use crate::protocol::moduli::{run_moduli, ModuliRun, ModuliSettings};
use serde_json::json;
use std::path::Path;

/// The floor: at most this many halvings of the starting strain (a factor 64).
pub const MAX_HALVINGS: usize = 6;

/// How the strain was chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct StrainSearch {
    /// (strain, contact events) of every try, in order.
    pub tried: Vec<(f64, usize)>,
    /// The strain of the returned result.
    pub chosen: f64,
    /// Whether no contact opened, closed or slid at the chosen strain.
    pub clean: bool,
}

/// Contacts that opened, closed or slid: per test the largest count over its runs, summed over
/// the three kinds and the three tests.
pub fn contact_events(r: &ModuliResult) -> usize {
    let tests = [&r.tests.uniaxial, &r.tests.pure_shear, &r.tests.biaxial];
    tests
        .iter()
        .filter_map(|t| t.as_ref())
        .map(|t| {
            ["contacts_opened", "contacts_closed", "contacts_slid"]
                .iter()
                .filter_map(|k| t.extra.get(*k).and_then(|v| v.as_u64()))
                .sum::<u64>() as usize
        })
        .sum()
}

/// Run the moduli tests from `s.spec.strain`, halving it while contacts open, close or slide.
pub fn run_moduli_auto_strain(
    packing: &Packing,
    packing_path: &Path,
    s: &ModuliSettings,
) -> Result<(ModuliRun, StrainSearch), String> {
    let mut s = s.clone();
    let mut tried = Vec::new();
    loop {
        let mut run = run_moduli(packing, packing_path, &s)?;
        let events = contact_events(&run.result);
        tried.push((s.spec.strain, events));
        if events == 0 || tried.len() > MAX_HALVINGS {
            let search = StrainSearch {
                tried,
                chosen: s.spec.strain,
                clean: events == 0,
            };
            run.result.extra.insert(
                "strain_search".into(),
                json!({
                    "tried": search.tried.iter().map(|(e, n)| json!([e, n])).collect::<Vec<_>>(),
                    "chosen": search.chosen,
                    "clean": search.clean,
                }),
            );
            return Ok((run, search));
        }
        s.spec.strain *= 0.5;
    }
}
