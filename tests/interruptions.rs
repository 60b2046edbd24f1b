//! Interruptions: `crossdem paper` and `crossdem validate` killed with SIGKILL mid-run, then run
//! again in the same folder. Every file left behind is whole (written by temporary file and rename,
//! so only `.NAME.PID.tmp` temporaries may be partial), and the rerun reuses every stage that had
//! finished (its file's modification time is unchanged) instead of recomputing it.

use crossdem::harness::scene::Scene;
use crossdem::io::{Packing, PackingFile};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

fn crossdem() -> Command {
    Command::new(env!("CARGO_BIN_EXE_crossdem"))
}

/// Start `args`, wait until `ready` exists, then kill -9; panics if the run ends first.
fn kill_when(args: &[&str], ready: &Path) {
    let mut child = crossdem()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !ready.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "{args:?} ended before {ready:?} appeared"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "{ready:?} never appeared"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
}

/// Every file under `dir` with its modification time.
fn files(dir: &Path) -> BTreeMap<PathBuf, SystemTime> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p, e.metadata().unwrap().modified().unwrap());
            }
        }
    }
    out
}

fn is_temporary(p: &Path) -> bool {
    let name = p.file_name().unwrap().to_string_lossy();
    name.starts_with('.') && name.ends_with(".tmp")
}

/// Every result file is whole: JSON parses, a packing CSV reads with its sidecar, any other CSV
/// has the header's number of fields on every line and ends with a newline.
fn assert_whole(dir: &Path) {
    for p in files(dir).keys().filter(|p| !is_temporary(p)) {
        let ext = p.extension().map(|e| e.to_string_lossy().into_owned());
        let text = || std::fs::read_to_string(p).unwrap();
        match ext.as_deref() {
            Some("json") => {
                serde_json::from_str::<serde_json::Value>(&text())
                    .unwrap_or_else(|e| panic!("{p:?} is not whole JSON: {e}"));
            }
            Some("csv") if p.with_extension("json").exists() => {
                Packing::read(p).unwrap_or_else(|e| panic!("{p:?}: {e}"));
            }
            Some("csv") => {
                let t = text();
                assert!(t.ends_with('\n'), "{p:?} is cut short");
                let mut lines = t.lines();
                let width = lines.next().unwrap().split(',').count();
                for l in lines {
                    assert_eq!(l.split(',').count(), width, "{p:?}: {l}");
                }
            }
            _ => {}
        }
    }
}

/// Files that existed before the rerun (stage results) and still have the same modification time.
fn assert_not_recomputed(before: &BTreeMap<PathBuf, SystemTime>, after: &Path, what: &[PathBuf]) {
    let now = files(after);
    for p in what {
        assert_eq!(before.get(p), now.get(p), "{p:?} was recomputed");
    }
}

#[test]
fn a_killed_paper_study_resumes_without_recomputing_finished_stages() {
    let dir = tempfile::tempdir().unwrap();
    let mut scene = Scene::quick();
    scene.grains.n = 150;
    scene.study.pressures = vec![1e5, 1e6];
    scene.study.alpha = vec![1.0];
    let config = dir.path().join("scene.toml");
    std::fs::write(&config, scene.to_toml()).unwrap();
    let out = dir.path().join("study");
    let args = [
        "paper",
        "--config",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    // the first pressure's moduli are written once its preparation and tests have finished
    kill_when(&args, &out.join("moduli").join("p1e5_alpha1.json"));
    assert!(
        !out.join("results.csv").exists(),
        "the study was not interrupted"
    );
    assert_whole(&out);
    let before = files(&out);
    // a stage is finished when its CSV exists (written after its sidecar); a sidecar alone is a
    // stage killed half-way, which the rerun redoes
    let finished: Vec<PathBuf> = before
        .keys()
        .filter(|p| !is_temporary(p))
        .filter(|p| {
            let s = p.to_string_lossy();
            (s.contains("/stages/") && p.with_extension("csv").exists()) || s.contains("/moduli/")
        })
        .cloned()
        .collect();
    assert!(
        finished.len() >= 11,
        "5 stages x 2 files and a moduli result: {finished:?}"
    );
    let o = crossdem().args(args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_not_recomputed(&before, &out, &finished);
    assert_whole(&out);
    let results = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(results.lines().count(), 3);
    // the resumed stages say so in the final packing's record
    let p = Packing::read(&out.join("packings/p1e5/packing.csv")).unwrap();
    assert!(p.meta["stages"]
        .as_array()
        .unwrap()
        .iter()
        .all(|s| s["resumed"] == true));
    // an edited study keeps its packings but never reuses moduli computed with other settings
    let resumed = files(&out);
    let moduli = out.join("moduli").join("p1e5_alpha1.json");
    let stages: Vec<PathBuf> = finished
        .iter()
        .filter(|p| p.to_string_lossy().contains("/stages/"))
        .cloned()
        .collect();
    scene.moduli.tol *= 10.0;
    std::fs::write(&config, scene.to_toml()).unwrap();
    let o = crossdem().args(args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_not_recomputed(&resumed, &out, &stages);
    assert_ne!(
        resumed.get(&moduli),
        files(&out).get(&moduli),
        "moduli computed with another tolerance were reused"
    );
}

#[test]
fn a_killed_validation_resumes_and_a_finished_one_is_not_recomputed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v");
    let args = [
        "validate",
        "--codes",
        "none",
        "--out",
        out.to_str().unwrap(),
    ];
    // the demonstration packing is written before crossdem's moduli start
    kill_when(&args, &out.join("prepare/packing.csv"));
    assert_whole(&out);
    let before = files(&out);
    let o = crossdem().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("preparing a packing"), "{err}");
    assert_not_recomputed(
        &before,
        &out,
        &[
            out.join("prepare/packing.csv"),
            out.join("prepare/packing.json"),
        ],
    );
    let result = out.join("crossdem.json");
    let first = std::fs::read_to_string(&result).unwrap();
    let mid = files(&out);
    let o = crossdem().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("crossdem: reusing"), "{err}");
    assert_not_recomputed(&mid, &out, std::slice::from_ref(&result));
    assert_eq!(std::fs::read_to_string(&result).unwrap(), first);
    assert_whole(&out);
}

/// `crossdem prepare` of 300 grains at 1 MPa by FIRE into `out`, with `extra` flags.
fn prepare_args(out: &Path, extra: &[&str]) -> Vec<String> {
    let fixed = [
        "prepare",
        "--n",
        "300",
        "--pressure",
        "1e6",
        "--method",
        "fire",
    ];
    fixed
        .iter()
        .chain(extra)
        .map(|s| s.to_string())
        .chain(["--out".to_string(), out.to_string_lossy().into_owned()])
        .collect()
}

/// Run to the end; its stderr.
fn prepare_log(args: &[String]) -> String {
    let o = crossdem().args(args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The FIRE stage's checkpoint files left in `dir/stages/`.
fn checkpoint_files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir.join("stages"))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.starts_with("4-fire.after-"))
        .collect();
    v.sort();
    v
}

/// The checkpoints among `files` that are whole (their position CSV exists: it is written last).
fn whole_checkpoints(files: &[String]) -> Vec<&str> {
    files
        .iter()
        .map(|f| f.as_str())
        .filter(|f| f.ends_with(".csv") && !f.ends_with(".vel.csv"))
        .collect()
}

/// Prepare whole in one folder; in another, kill -9 once checkpoint `kill_at` exists and rerun.
/// The rerun's log must start with `resumes_with`, its packing must be the whole run's bits, and
/// it must leave no checkpoint. Returns the checkpoint files left by the kill.
fn kill_inside_fire_stage(extra: &[&str], kill_at: u64, resumes_with: &str) -> Vec<String> {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let whole = prepare_log(&prepare_args(a.path(), extra));
    assert!(whole.contains("scaling step 0,"), "{whole}");
    let argv = prepare_args(b.path(), extra);
    let argv: Vec<&str> = argv.iter().map(|s| s.as_str()).collect();
    let ready = b.path().join(format!("stages/4-fire.after-{kill_at}.csv"));
    kill_when(&argv, &ready);
    assert_whole(b.path());
    let left = checkpoint_files(b.path());
    let resumed = prepare_log(&prepare_args(b.path(), extra));
    // the rerun starts at the checkpoint, not at the stage's beginning
    let first = resumed
        .lines()
        .find(|l| l.contains("stage 4/4 fire: "))
        .unwrap();
    assert!(first.contains(resumes_with), "resumed with {first}");
    assert!(!resumed.contains("scaling step 0,"), "{resumed}");
    // every checkpoint continues from the state read back, so the bits are those of a whole run
    for f in ["packing.csv", "stages/4-fire.csv"] {
        assert_eq!(
            std::fs::read(a.path().join(f)).unwrap(),
            std::fs::read(b.path().join(f)).unwrap(),
            "{f} differs from the uninterrupted run's"
        );
    }
    // the finished stage leaves no checkpoint
    assert_eq!(checkpoint_files(b.path()), Vec::<String>::new());
    left
}

#[test]
fn a_preparation_killed_after_a_fire_scaling_step_resumes_there() {
    // at the default cadence no relaxation of 300 grains is long enough for a checkpoint inside
    // it: checkpoint 3 is the one after scaling step 3
    let left = kill_inside_fire_stage(&[], 3, "scaling step 3,");
    // the kill may land between the new checkpoint's CSV and the removal of the one before
    let whole = whole_checkpoints(&left);
    assert_eq!(whole.last(), Some(&"4-fire.after-3.csv"), "{left:?}");
    assert!(whole.len() <= 2, "{left:?}");
    assert!(!left.iter().any(|f| f.ends_with(".vel.csv")), "{left:?}");
}

#[test]
fn a_preparation_killed_inside_a_fire_relaxation_resumes_there() {
    // every 500 steps: checkpoints 11 to 39 fall inside the relaxation after scaling step 2
    let left = kill_inside_fire_stage(
        &["--checkpoint-every", "500"],
        20,
        "relaxing after scaling step 2:",
    );
    // one whole checkpoint, or two when the kill lands before the older one is removed (the
    // kill may also catch the next one half-written: its velocities and sidecar without its CSV,
    // which the rerun ignores and overwrites); the newest whole one has its velocities
    let mut whole = whole_checkpoints(&left);
    whole.sort_by_key(|f| f.len());
    assert!((1..=2).contains(&whole.len()), "{left:?}");
    let newest = whole.last().unwrap();
    let vel = newest.replace(".csv", ".vel.csv");
    assert!(
        left.contains(&vel),
        "no velocities beside {newest}: {left:?}"
    );
}
