//! Exit codes and outputs that tell the truth: `run` exits 1 when the reference code did not
//! converge; `--codes all` means every installed code (the missing ones listed, the exit by the
//! checks) while a named code that is missing is exit 2; bad input leaves no output folder behind;
//! `--lmp` and `CROSSDEM_LMP` point at another executable; a partial scene file takes the defaults
//! for the rest. The runs that need LAMMPS use the real `lmp` on the 108-grain FCC crystal or with
//! a budget of a few relaxation steps, so each takes a second or two.

mod common;

use common::cli::{codes_run, read_json};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const FCC: &str = "reference_inputs/packings/fcc.csv";
const RANDOM500: &str = "reference_inputs/packings/random500.csv";

fn crossdem(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_crossdem"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

/// `crossdem run --code lammps --packing PACKING EXTRA...`.
fn run_lammps(packing: &str, extra: &[&str], env: &[(&str, &str)]) -> Output {
    let mut args = vec!["run", "--code", "lammps", "--packing", packing];
    args.extend(extra);
    crossdem(&args, env)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Exit code 2 and one line on stderr that contains every needle.
fn expect_exit_2(o: &Output, needles: &[&str]) -> String {
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim().lines().count(), 1, "one line expected: {err:?}");
    for n in needles {
        assert!(err.contains(n), "{err:?} does not say {n:?}");
    }
    err
}

#[test]
fn run_exits_1_when_the_reference_code_did_not_converge() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = out.to_str().unwrap();
    // five relaxation steps cannot bring a random packing to 1e-8
    let r = run_lammps(RANDOM500, &["--max-steps", "5", "--out", o], &[]);
    let err = text(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    let last = err.trim().lines().last().unwrap();
    assert!(
        last.contains("lammps did not converge to tol 1e-8"),
        "{last}"
    );
    assert!(last.contains("uniaxial: residual"), "{last}");
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    assert_eq!(result["tests"]["uniaxial"]["converged"], false);
    assert_eq!(
        text(&r.stdout).trim(),
        serde_json::to_string_pretty(&result).unwrap()
    );

    // the same run with the default budget converges on the crystal: exit 0
    let r = run_lammps(FCC, &["--out", o], &[]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r.stderr));
}

#[test]
fn validate_all_runs_the_installed_codes_and_lists_the_missing_ones() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v");
    let nowhere = dir.path().join("nowhere");
    let (lig, yade) = (nowhere.join("liggghts"), nowhere.join("yade"));
    let env = [
        ("CROSSDEM_LIGGGHTS", lig.to_str().unwrap()),
        ("CROSSDEM_YADE", yade.to_str().unwrap()),
    ];
    let v = crossdem(
        &["validate", "--packing", FCC, "--out", out.to_str().unwrap()],
        &env,
    );
    let err = text(&v.stderr);
    assert_eq!(v.status.code(), Some(0), "{}\n{err}", text(&v.stdout));
    assert!(err.contains("not run: liggghts"), "{err}");
    assert!(err.contains("not run: yade"), "{err}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## Codes not run"), "{report}");
    assert!(report.contains("CROSSDEM_YADE"), "{report}");
    let json = read_json(&out.join("report.json"));
    assert_eq!(codes_run(&json), ["crossdem", "lammps"]);
}

#[test]
fn a_named_code_that_is_missing_is_exit_2_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v");
    let o = out.to_str().unwrap();
    let nowhere = dir.path().join("nowhere/yade");
    let env = [("CROSSDEM_YADE", nowhere.to_str().unwrap())];
    let v = crossdem(
        &[
            "validate",
            "--packing",
            FCC,
            "--codes",
            "lammps,yade",
            "--out",
            o,
        ],
        &env,
    );
    expect_exit_2(
        &v,
        &[
            "field `--codes`",
            "CROSSDEM_YADE",
            "leave it out of --codes",
        ],
    );
    assert!(!out.exists());
    // without the variable the message names the apt package
    let v = crossdem(
        &["bench", "--packing", FCC, "--codes", "yade", "--out", o],
        &[("PATH", "/nonexistent")],
    );
    expect_exit_2(
        &v,
        &["field `--codes`", "apt-get install -y yade", "--yade"],
    );
    assert!(!out.exists());
    // `all` with nothing installed: nothing to validate against
    let every = [
        ("CROSSDEM_LMP", nowhere.to_str().unwrap()),
        ("CROSSDEM_LIGGGHTS", nowhere.to_str().unwrap()),
        ("CROSSDEM_YADE", nowhere.to_str().unwrap()),
    ];
    let v = crossdem(&["validate", "--packing", FCC, "--out", o], &every);
    expect_exit_2(&v, &["no reference code is installed", "--codes none"]);
    assert!(!out.exists());
}

#[test]
fn lmp_flag_and_variable_point_at_another_executable() {
    let Some(lmp) = which("lmp") else {
        panic!("lmp is not installed (apt-get install -y lammps)");
    };
    let dir = tempfile::tempdir().unwrap();
    let marker = dir.path().join("used");
    let wrapper = dir.path().join("my-lmp");
    std::fs::write(
        &wrapper,
        format!(
            "#!/bin/sh\ntouch '{}'\nexec '{}' \"$@\"\n",
            marker.display(),
            lmp.display()
        ),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&wrapper, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = dir.path().join("run");
    let o = out.to_str().unwrap();
    let w = wrapper.to_str().unwrap();
    let r = run_lammps(FCC, &["--lmp", w, "--out", o], &[]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r.stderr));
    assert!(marker.exists(), "--lmp was not used");
    std::fs::remove_file(&marker).unwrap();
    let r = run_lammps(FCC, &["--out", o], &[("CROSSDEM_LMP", w)]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r.stderr));
    assert!(marker.exists(), "CROSSDEM_LMP was not used");
    // a path that is not an executable is refused, naming the flag
    let fresh = dir.path().join("fresh");
    let f = fresh.to_str().unwrap();
    let r = run_lammps(FCC, &["--lmp", FCC, "--out", f], &[]);
    expect_exit_2(&r, &["field `--lmp`", "not an executable file"]);
    assert!(!fresh.exists());
}

fn which(program: &str) -> Option<PathBuf> {
    std::env::split_paths(&std::env::var_os("PATH")?)
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

fn bad_packing(dir: &Path) -> PathBuf {
    let p = dir.join("bad.csv");
    std::fs::write(&p, "id,x,y,z,r\n1,0,abc,0,1e-4\n").unwrap();
    std::fs::write(dir.join("bad.json"), r#"{"L":[1e-3,1e-3,1e-3]}"#).unwrap();
    p
}

#[test]
fn bad_input_leaves_no_output_folder() {
    let dir = tempfile::tempdir().unwrap();
    let bad = bad_packing(dir.path());
    let b = bad.to_str().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let golden = dir.path().join("golden.json");
    std::fs::write(&golden, "{not json").unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["validate", "--packing", b], "bad.csv:2: field `y`"),
        (
            vec!["validate", "--packing", b, "--codes", "none"],
            "bad.csv:2",
        ),
        (
            vec!["validate", "--against", golden.to_str().unwrap()],
            "golden.json",
        ),
        (
            vec!["validate", "--packing", FCC, "--timeout", "0"],
            "field `--timeout`",
        ),
        (
            vec!["validate", "--packing", FCC, "--np", "0"],
            "field `--np`",
        ),
        (vec!["bench", "--packing", b], "bad.csv:2: field `y`"),
        (
            vec!["bench", "--packing", b, "--codes", "none"],
            "bad.csv:2",
        ),
        (
            vec!["speed-vs-error", "--packing", b],
            "bad.csv:2: field `y`",
        ),
        (
            vec!["speed-vs-error", "--packing", b, "--codes", "all"],
            "bad.csv:2",
        ),
        (
            vec!["speed-vs-error", "--packing", b, "--codes", "none"],
            "bad.csv:2",
        ),
        (
            vec![
                "speed-vs-error",
                "--packing",
                FCC,
                "--codes",
                "lammps,abaqus",
            ],
            "field `--codes`: unknown code \"abaqus\"",
        ),
        (
            vec!["speed-vs-error", "--packing", FCC, "--np", "0"],
            "field `--np`",
        ),
        (
            vec!["bench", "--packing", FCC, "--codes", "all,none"],
            "field `--codes`",
        ),
        (vec!["run", "--code", "lammps", "--packing", b], "bad.csv:2"),
        (
            vec![
                "run",
                "--code",
                "lammps",
                "--packing",
                FCC,
                "--max-steps",
                "0",
            ],
            "field `--max-steps`",
        ),
    ];
    for (args, needle) in cases {
        let mut all = args.clone();
        all.extend(["--out", o]);
        let r = crossdem(&all, &[]);
        expect_exit_2(&r, &[needle]);
        assert!(!out.exists(), "{args:?}: the output folder was created");
    }
}

#[test]
fn a_partial_scene_file_takes_the_defaults_for_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let partial = dir.path().join("partial.toml");
    std::fs::write(&partial, "[prepare]\ntol_imbalance = 1e-10\n").unwrap();
    let p = partial.to_str().unwrap();
    let full = crossdem(&["paper", "--print-config"], &[]);
    assert_eq!(full.status.code(), Some(0));
    let mut want: toml::Value = toml::from_str(&text(&full.stdout)).unwrap();
    let tol = &mut want["prepare"]["tol_imbalance"];
    assert_eq!(
        tol.as_float(),
        Some(1e-6),
        "the default tol_imbalance moved"
    );
    *tol = toml::Value::Float(1e-10);
    for cmd in ["paper", "prepare"] {
        let o = crossdem(&[cmd, "--config", p, "--print-config"], &[]);
        assert_eq!(o.status.code(), Some(0), "{cmd}: {}", text(&o.stderr));
        let got: toml::Value = toml::from_str(&text(&o.stdout)).unwrap();
        assert_eq!(got, want, "{cmd}");
    }
    // unknown keys are still refused, naming the key and its line
    std::fs::write(
        &partial,
        "[prepare]\ntol_imbalance = 1e-10\ntol_imbalanse = 1\n",
    )
    .unwrap();
    for cmd in ["paper", "prepare"] {
        let o = crossdem(&[cmd, "--config", p, "--print-config"], &[]);
        expect_exit_2(&o, &["partial.toml:3: field `prepare.tol_imbalanse`"]);
    }
}
