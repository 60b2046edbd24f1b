//! Results kept beside a fingerprint of their inputs: a rerun reuses a finished result only when
//! nothing it depends on has changed (the executable, the packing's bytes, the settings), so a
//! killed study resumes and an edited one never reads a stale number.

use super::{write_atomic, Packing};
use crate::compare::ModuliResult;
use crate::progress::Progress;
use anyhow::anyhow;
use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::path::Path;

/// A digest of what a result depends on: the running executable (a rebuilt engine gives a new
/// result), the packing's grains and cell, bit for bit (not its sidecar's record, which a resumed
/// preparation rewrites), and `inputs` (the settings, written out in full, e.g. with `{:?}`).
pub fn fingerprint(packing: &Packing, inputs: &str) -> String {
    let mut h = DefaultHasher::new();
    if let Some(m) = std::env::current_exe().ok().and_then(|e| e.metadata().ok()) {
        m.len().hash(&mut h);
        format!("{:?}", m.modified().ok()).hash(&mut h);
    }
    packing.ids.hash(&mut h);
    for (x, r) in packing.pos.iter().zip(&packing.radius) {
        for v in [x.x, x.y, x.z, *r] {
            v.to_bits().hash(&mut h);
        }
    }
    format!("{:?}", packing.cell).hash(&mut h);
    inputs.hash(&mut h);
    format!("{:016x}", h.finish())
}

/// The result an earlier run left at `path` whose extension `key` holds `fingerprint`.
pub fn finished(path: &Path, key: &str, fingerprint: &str) -> Option<ModuliResult> {
    let r = ModuliResult::from_json(&std::fs::read_to_string(path).ok()?).ok()?;
    (r.extra.get(key).and_then(|v| v.as_str()) == Some(fingerprint)).then_some(r)
}

/// Reuse the result at `path` if an earlier run finished it with the same `fingerprint` (under
/// the extension `key`), else compute it and write it atomically with the fingerprint added. A
/// reused result is reported to `progress` as a line starting with `label`.
pub fn cached(
    path: &Path,
    key: &str,
    fingerprint: &str,
    (label, progress): (&str, &dyn Progress),
    compute: impl FnOnce() -> anyhow::Result<ModuliResult>,
) -> anyhow::Result<ModuliResult> {
    if let Some(r) = finished(path, key, fingerprint) {
        progress.line(&format!(
            "{label}: reusing {} (finished earlier with the same inputs)",
            path.display()
        ));
        return Ok(r);
    }
    let mut r = compute()?;
    r.extra.insert(key.into(), fingerprint.into());
    let text = serde_json::to_string_pretty(&r)?;
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| anyhow!("cannot create {}: {e}", d.display()))?;
    }
    write_atomic(path, text.as_bytes())
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::PackingFile;

    fn result() -> ModuliResult {
        let golden = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/reference_inputs/golden/fcc.json"
        );
        ModuliResult::from_json(&std::fs::read_to_string(golden).unwrap()).unwrap()
    }

    #[test]
    fn a_result_is_reused_only_under_the_same_fingerprint() {
        let dir = std::env::temp_dir().join(format!("crossdem_reuse_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let golden = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/reference_inputs/packings/fcc.csv"
        );
        let mut packing = Packing::read(Path::new(golden)).unwrap();
        let out = dir.join("r/m.json");
        let a = fingerprint(&packing, "tol 1e-8");
        assert_ne!(a, fingerprint(&packing, "tol 1e-9"), "settings change it");
        packing.meta.insert("note".into(), "resumed".into());
        assert_eq!(a, fingerprint(&packing, "tol 1e-8"), "the record does not");
        let mut runs = 0;
        for _ in 0..2 {
            cached(&out, "k", &a, ("t", &crate::progress::Silent), || {
                runs += 1;
                Ok(result())
            })
            .unwrap();
        }
        assert_eq!(runs, 1, "the second call reuses the first result");
        packing.pos[0].x = f64::from_bits(packing.pos[0].x.to_bits() + 1);
        let b = fingerprint(&packing, "tol 1e-8");
        assert_ne!(a, b, "one grain moved by one ulp changes it");
        assert!(finished(&out, "k", &b).is_none());
        assert!(finished(&out, "other", &a).is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
