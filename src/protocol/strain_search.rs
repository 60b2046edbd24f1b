//! `--strain auto` for the moduli command: start from the law's automatic amplitude
//! (`survey::auto_strain_law`: for Hertz-Mindlin 1e-3 of the mean overlap ratio) and halve the
//! strain while any contact opens, closes or slides in any run, down to a floor of
//! [`MAX_HALVINGS`] halvings. Events that the strain does not cause do not fall with it (in a large
//! packing a few pairs sit at the edge of touching and close during any relaxation): when the count
//! has not fallen over two halvings the search stops at a plateau. The result is the run at the
//! largest strain with the fewest events. The strains tried, their contact events, the strain
//! chosen and why the search stopped are reported in the result's `strain_search` extension.
//! Where no strain in reach keeps every contact (near jamming, alpha = 0), the extension also says
//! which modulus the result gives (the secant at the chosen strain) and how far each is from the
//! exact linear one (`--relax exact` on the same packing and law): its `secant` block.

use crate::compare::anchor::{percent, ANCHORED};
use crate::compare::ModuliResult;
use crate::io::Packing;
use crate::protocol::moduli::{run_moduli, ModuliRun, ModuliSettings, RelaxChoice};
use serde_json::{json, Map, Value};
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
    /// Why the search stopped: `clean`, `plateau` (the events did not fall over two halvings)
    /// or `floor`.
    pub stopped: &'static str,
}

/// Contacts that opened, closed or slid: per test the largest count over its runs, summed over
/// the three kinds and the three tests.
pub fn contact_events(r: &ModuliResult) -> usize {
    let tests = [&r.tests.uniaxial, &r.tests.pure_shear, &r.tests.biaxial];
    tests
        .iter()
        .filter_map(|t| t.as_ref())
        .filter_map(crate::compare::anchor::contact_events)
        .sum::<u64>() as usize
}

/// The `secant` block: the relaxed moduli at the strain `r` was run at against the exact linear
/// ones of `linear`, each as {secant, linear, rel} with rel = (secant - linear) / linear.
pub fn secant_block(r: &ModuliResult, linear: &ModuliResult) -> Value {
    let mut m = Map::new();
    m.insert(
        "modulus".into(),
        json!(format!("secant at strain {:e}", r.strain)),
    );
    for q in ANCHORED {
        if let (Some(sec), Some(lin)) =
            (q.value(&r.moduli.relaxed), q.value(&linear.moduli.relaxed))
        {
            m.insert(
                q.key().into(),
                json!({"secant": sec, "linear": lin, "rel": (sec - lin) / lin}),
            );
        }
    }
    Value::Object(m)
}

/// One line on a `secant` block: the largest relative distance of a relaxed modulus.
pub fn secant_line(block: &Value) -> String {
    let worst = ANCHORED
        .iter()
        .filter_map(|q| Some((q.key(), block.get(q.key())?.get("rel")?.as_f64()?)))
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
    let what = block["modulus"].as_str().unwrap_or("secant");
    match worst {
        Some((k, rel)) => format!(
            "the moduli are the {what}; relaxed {k} is {} from the linear one (the largest \
             distance; see strain_search.secant)",
            percent(rel)
        ),
        None => format!("the moduli are the {what}"),
    }
}

/// Run the moduli tests from `s.spec.strain`, halving it while contacts open, close or slide.
pub fn run_moduli_auto_strain(
    packing: &Packing,
    packing_path: &Path,
    s: &ModuliSettings,
) -> anyhow::Result<(ModuliRun, StrainSearch)> {
    let mut s = s.clone();
    let mut tried: Vec<(f64, usize)> = Vec::new();
    let mut best: Option<(ModuliRun, usize, f64)> = None;
    let stopped = loop {
        let run = run_moduli(packing, packing_path, &s)?;
        let events = contact_events(&run.result);
        tried.push((s.spec.strain, events));
        if best.as_ref().is_none_or(|b| events < b.1) {
            best = Some((run, events, s.spec.strain));
        }
        let k = tried.len();
        if events == 0 {
            break "clean";
        }
        if k >= 3 && tried[k - 1].1 >= tried[k - 2].1 && tried[k - 2].1 >= tried[k - 3].1 {
            break "plateau";
        }
        if k > MAX_HALVINGS {
            break "floor";
        }
        s.spec.strain *= 0.5;
    };
    let (mut run, events, chosen) = best.expect("at least one run");
    let search = StrainSearch {
        tried,
        chosen,
        clean: events == 0,
        stopped,
    };
    let mut block = json!({
        "tried": search.tried.iter().map(|(e, n)| json!([e, n])).collect::<Vec<_>>(),
        "chosen": search.chosen,
        "clean": search.clean,
        "stopped": search.stopped,
    });
    if !search.clean {
        let mut exact = s.clone();
        exact.relax = RelaxChoice::Exact;
        exact.spec.strain = chosen;
        let linear = run_moduli(packing, packing_path, &exact)?.result;
        block["secant"] = secant_block(&run.result, &linear);
    }
    run.result.extra.insert("strain_search".into(), block);
    Ok((run, search))
}
