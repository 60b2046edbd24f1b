//! The verdict on a result's moduli, the same for crossdem's runs and the reference codes' parsed
//! results: a relaxed modulus above its affine value, or a negative one with friction, is a
//! failure; `converged` holds only when every relaxation reached its tolerance and nothing
//! failed. Pa, compression positive.

use crate::schema::{ModuliResult, ModuliSet};
use serde_json::{json, Value};

/// The physical checks on a result's moduli: a relaxed modulus above its affine value (by more
/// than the pressure: the pre-stress terms of the Cauchy stress are of order p), or, with friction
/// (alpha > 0), a relaxed modulus below -p. Each failure as a sentence.
pub fn physical_failures(r: &ModuliResult) -> Vec<String> {
    let slack = r.pressure.abs();
    let named = |m: &ModuliSet| {
        [
            ("M", m.m),
            ("K", m.k),
            ("mu_pure_shear", m.mu_pure_shear),
            ("mu_biaxial", m.mu_biaxial),
        ]
    };
    let mut out = Vec::new();
    for ((name, rel), (_, aff)) in named(&r.moduli.relaxed)
        .into_iter()
        .zip(named(&r.moduli.affine))
    {
        let (Some(rel), Some(aff)) = (rel, aff) else {
            continue;
        };
        if !rel.is_finite() {
            out.push(format!("relaxed {name} is {rel}"));
        } else if rel > aff + slack {
            out.push(format!(
                "relaxed {name} {rel:.4e} Pa is above its affine value {aff:.4e} Pa (relaxation \
                 can only soften)"
            ));
        } else if r.alpha > 0.0 && rel < -slack {
            out.push(format!(
                "relaxed {name} {rel:.4e} Pa is negative with friction (alpha {})",
                r.alpha
            ));
        }
    }
    out
}

/// Record the verdict in a result: `failures` (the physical checks' sentences and the caller's
/// own `reasons`) and `converged`, true only when `reached` (every relaxation reached its
/// tolerance) and nothing failed. Keys are added, none renamed (`crossdem.moduli.v1`).
pub fn record_verdict(r: &mut ModuliResult, reached: bool, reasons: Vec<String>) {
    let mut failures = reasons;
    failures.extend(physical_failures(r));
    let ok = reached && failures.is_empty();
    r.extra.insert("converged".into(), Value::Bool(ok));
    r.extra.insert("failures".into(), json!(failures));
}

/// The failures a result records (empty when none, or for a result written before the key).
pub fn failures(r: &ModuliResult) -> Vec<String> {
    r.extra
        .get("failures")
        .and_then(|v| v.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relaxed_above_affine_or_negative_with_friction_fails_the_verdict() {
        let text = include_str!("../../reference_inputs/golden/fcc.json");
        let good = ModuliResult::from_json(text).unwrap();
        assert!(physical_failures(&good).is_empty());
        let mut r = good.clone();
        r.moduli.relaxed.k = Some(2.0 * good.moduli.affine.k.unwrap());
        r.moduli.relaxed.mu_biaxial = Some(-1e8);
        record_verdict(&mut r, true, Vec::new());
        assert_eq!(r.extra["converged"], false);
        let why = failures(&r).join("; ");
        assert!(
            why.contains("relaxed K") && why.contains("above its affine"),
            "{why}"
        );
        assert!(
            why.contains("mu_biaxial") && why.contains("negative"),
            "{why}"
        );
    }
}
