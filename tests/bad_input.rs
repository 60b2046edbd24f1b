//! Bad input: every case exits with code 2 and one line naming the file, line and field, without
//! a panic and without writing anything (a previous result stays as it was); the packing, sidecar
//! and scene parsers never panic on arbitrary or near-valid bytes.

use crossdem::io::PackingFile;
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::Command;

const GOOD_CSV: &str = "id,x,y,z,r\n1,1e-4,1e-4,1e-4,1e-4\n2,5e-4,1e-4,1e-4,1e-4\n";
const GOOD_JSON: &str = r#"{"L":[1e-3,1e-3,1e-3]}"#;

fn packing(dir: &Path, csv: &str, json: &str) -> PathBuf {
    let p = dir.join("p.csv");
    std::fs::write(&p, csv).unwrap();
    std::fs::write(dir.join("p.json"), json).unwrap();
    p
}

/// Run crossdem; return (exit code, stderr).
fn crossdem(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn expect_error(args: &[&str], needle: &str) {
    let (code, err) = crossdem(args);
    assert_eq!(code, 2, "{args:?}: exit code {code}, stderr: {err}");
    assert!(
        err.contains(needle),
        "{args:?}: {err:?} does not name {needle:?}"
    );
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert_eq!(
        err.trim().lines().count(),
        1,
        "{args:?}: one line expected, got {err:?}"
    );
}

/// [`expect_error`] of `moduli --packing PACKING --out OUT`.
fn expect_moduli_error(packing: &Path, out: &Path, needle: &str) {
    let (p, o) = (packing.to_str().unwrap(), out.to_str().unwrap());
    expect_error(&["moduli", "--packing", p, "--out", o], needle);
}

#[test]
fn malformed_packings_name_file_line_and_field() {
    let cases: &[(&str, &str, &str)] = &[
        (
            "id,x,y,r\n1,0,0,1e-4\n",
            GOOD_JSON,
            "p.csv:1: field `z`: missing column",
        ),
        (
            "id,x,y,z,r\n1,0,abc,0,1e-4\n",
            GOOD_JSON,
            "p.csv:2: field `y`: not a number",
        ),
        (
            "id,x,y,z,r\n1,0,0,0,1e-4,9\n",
            GOOD_JSON,
            "p.csv:2: field `record`: extra fields",
        ),
        ("", GOOD_JSON, "p.csv: empty file"),
        ("id,x,y,z,r\n", GOOD_JSON, "p.csv: no particles"),
        (
            "id,x,y,z,r\n1,NaN,0,0,1e-4\n",
            GOOD_JSON,
            "p.csv:2: field `x`: not finite",
        ),
        (
            "id,x,y,z,r\n1,0,inf,0,1e-4\n",
            GOOD_JSON,
            "p.csv:2: field `y`: not finite",
        ),
        (
            "id,x,y,z,r\n1,0,0,0,-1e-4\n",
            GOOD_JSON,
            "p.csv:2: field `r`: radius must be > 0",
        ),
        (
            "id,x,y,z,r\n3,0,0,0,1e-4\n3,5e-4,0,0,1e-4\n",
            GOOD_JSON,
            "p.csv:3: field `id`: duplicate id 3",
        ),
        (GOOD_CSV, r#"{"note":1}"#, "p.json: field `L`: missing"),
        (
            GOOD_CSV,
            r#"{"L":[1e-3,-1e-3,1e-3]}"#,
            "p.json: field `L`: cell lengths must be > 0",
        ),
        (
            GOOD_CSV,
            r#"{"h":[[1e-3,0,0],[2e-3,0,0],[0,0,1e-3]]}"#,
            "p.json: field `h`: cell matrix is singular",
        ),
        (
            GOOD_CSV,
            r#"{"L":[3e-4,1e-3,1e-3]}"#,
            "thinner than two largest diameters",
        ),
        (GOOD_CSV, "{\"L\": [1e-3,", "p.json:1: invalid JSON"),
    ];
    for (csv, json, needle) in cases {
        let dir = tempfile::tempdir().unwrap();
        let p = packing(dir.path(), csv, json);
        let out = dir.path().join("out");
        expect_moduli_error(&p, &out, needle);
        assert!(!out.exists(), "nothing may be written for {needle}");
    }
}

#[test]
fn out_of_range_flags_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let p = packing(dir.path(), GOOD_CSV, GOOD_JSON);
    let ps = p.to_str().unwrap();
    let bad_flags: [(&[&str], &str); 8] = [
        (&["--alpha=-1"][..], "field `--alpha`"),
        (&["--friction=-0.1"][..], "field `--friction`"),
        (&["--strain", "0.1"][..], "field `--strain`"),
        (&["--strain", "abc"][..], "field `--strain`"),
        (&["--tol", "nan"][..], "field `--tol`"),
        (&["--dt-factor", "1.5"][..], "stable limit"),
        (&["--relax", "magic"][..], "field `--relax`"),
        (&["--damping", "local:1.5"][..], "field `--damping`"),
    ];
    for (flags, want) in bad_flags {
        let args: Vec<&str> = ["moduli", "--packing", ps]
            .iter()
            .chain(flags)
            .copied()
            .collect();
        expect_error(&args, want);
    }
    expect_error(
        &["run", "--code", "abaqus", "--packing", ps],
        "field `--code`",
    );
    let (code, err) = crossdem(&["moduli", "--packing", ps, "--no-such-flag"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--no-such-flag"));
}

#[test]
fn an_unwritable_output_is_an_error_with_exit_code_2() {
    let p = crossdem::lattice::fcc(3, 1e-4, 1e-4);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fcc.csv");
    p.write(&path).unwrap();
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("sub").join("r.json");
    let (code, err) = crossdem(&[
        "moduli",
        "--packing",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-linearity",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(!err.contains("panicked"));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn the_packing_parser_never_panics(csv in proptest::collection::vec(any::<u8>(), 0..300),
                                       json in proptest::collection::vec(any::<u8>(), 0..120)) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("p.csv");
        std::fs::write(&p, &csv).unwrap();
        std::fs::write(dir.path().join("p.json"), &json).unwrap();
        let _ = crossdem::io::Packing::read(&p);
    }

    #[test]
    fn near_valid_packings_never_panic(rows in proptest::collection::vec(
        (any::<u32>(), -1e-3f64..2e-3, -1e-3f64..2e-3, -1e-3f64..2e-3, -1e-4f64..2e-4), 0..20),
        l in -1e-3f64..3e-3) {
        let dir = tempfile::tempdir().unwrap();
        let mut csv = String::from("id,x,y,z,r\n");
        for (id, x, y, z, r) in rows {
            csv.push_str(&format!("{id},{x},{y},{z},{r}\n"));
        }
        let p = packing(dir.path(), &csv, &format!("{{\"L\":[{l},{l},{l}]}}"));
        if let Ok(pk) = crossdem::io::Packing::read(&p) {
            prop_assert!(pk.radius.iter().all(|r| *r > 0.0));
        }
    }
}

/// A scene TOML (the quick preset) with `edit` applied to its text.
fn scene(dir: &Path, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, edit(crossdem::harness::scene::Scene::quick().to_toml())).unwrap();
    p
}

#[test]
fn prepare_refuses_bad_flags_and_configs_without_creating_its_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let unknown = scene(dir.path(), "scene.toml", |t| {
        t.replace("[grains]", "[grains]\ncolour = 3")
    });
    let line = std::fs::read_to_string(&unknown)
        .unwrap()
        .lines()
        .position(|l| l.starts_with("colour"))
        .unwrap()
        + 1;
    let bad_value = scene(dir.path(), "range.toml", |t| {
        t.replace("phi_stop = 0.62", "phi_stop = 0.7")
    });
    let garbage = dir.path().join("g.toml");
    std::fs::write(&garbage, "[grains\nn = = 3\n").unwrap();
    let config = |p: &Path| {
        vec![
            "--pressure=1e5".into(),
            "--config".into(),
            p.to_str().unwrap().into(),
        ]
    };
    let cases: Vec<(Vec<String>, String)> = vec![
        (
            config(&bad_value),
            "field `prepare.phi_stop`: must be in".into(),
        ),
        (config(&garbage), "g.toml:1".into()),
        (
            vec!["--pressure=-1e5".into()],
            "field `--pressure`: pressure must be > 0 Pa".into(),
        ),
        (vec!["--pressure=nan".into()], "field `--pressure`".into()),
        (
            vec![
                "--pressure=1e5".into(),
                "--config".into(),
                unknown.to_str().unwrap().into(),
            ],
            format!("scene.toml:{line}: field `grains.colour`: unknown field `colour`"),
        ),
        (
            vec![
                "--pressure=1e5".into(),
                "--config".into(),
                dir.path().join("none.toml").to_str().unwrap().into(),
            ],
            "none.toml: cannot read".into(),
        ),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["prepare", "--n", "100", "--out", o];
        args.extend(extra.iter().map(|s| s.as_str()));
        expect_error(&args, &needle);
        assert!(!out.exists(), "{needle}: the output folder was created");
    }
    assert!(!out.exists());
}

#[test]
fn usage_errors_are_one_line_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let p = packing(dir.path(), GOOD_CSV, GOOD_JSON);
    let ps = p.to_str().unwrap();
    let moduli_flags: [(&str, &str); 4] = [
        (
            "--no-such-flag",
            "field `--no-such-flag`: unexpected argument",
        ),
        ("--strain=0.5", "field `--strain`"),
        ("--strain=-1e-3", "field `--strain`"),
        ("--alpha=x", "field `--alpha"),
    ];
    for (flag, needle) in moduli_flags {
        expect_error(&["moduli", "--packing", ps, flag], needle);
    }
    let others: [(&[&str], &str); 4] = [
        (&["stress-test", "--bogus"], "field `--bogus`"),
        (&["moduli"], "field `--packing"),
        (&["validate", "--codes", "abaqus"], "field `--codes`"),
        (
            &["validate", "--alpha=-1", "--codes", "none"],
            "field `--alpha`",
        ),
    ];
    for (args, needle) in others {
        expect_error(args, needle);
    }
    let (code, out) = {
        let o = Command::new(env!("CARGO_BIN_EXE_crossdem"))
            .arg("--help")
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
        )
    };
    assert_eq!(code, Some(0));
    assert!(out.contains("stress-test"));
}

#[test]
fn unwritable_outputs_are_one_line_errors_and_previous_results_stay() {
    let dir = tempfile::tempdir().unwrap();
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, "x").unwrap();
    let under = blocker.join("sub");
    let u = under.to_str().unwrap();
    expect_error(&["stress-test", "--out", u], "field `--out`: cannot create");
    expect_error(
        &["prepare", "--n", "30", "--pressure", "1e5", "--out", u],
        "file/sub",
    );
    expect_error(
        &["validate", "--codes", "none", "--out", u],
        "cannot create",
    );
    let fcc = crossdem::lattice::fcc(3, 1e-4, 1e-4);
    let path = dir.path().join("fcc.csv");
    fcc.write(&path).unwrap();
    expect_error(
        &[
            "moduli",
            "--packing",
            path.to_str().unwrap(),
            "--no-linearity",
            "--strain",
            "1e-8",
            "--out",
            under.join("r.json").to_str().unwrap(),
        ],
        "file/sub/r.json: field `--out`: cannot write",
    );
    // a bad run leaves a previous result as it was
    let previous = dir.path().join("r.json");
    std::fs::write(&previous, "previous").unwrap();
    let bad = packing(dir.path(), "id,x,y,z,r\n1,0,0,0,-1\n", GOOD_JSON);
    expect_moduli_error(&bad, &previous, "field `r`");
    assert_eq!(std::fs::read_to_string(&previous).unwrap(), "previous");
}

/// A JSON number that may be zero, negative, tiny, huge or out of f64's range.
fn wild_number() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>()
            .prop_filter("finite", |x| x.is_finite())
            .prop_map(|x| format!("{x:e}")),
        (-1e-2f64..1e-2).prop_map(|x| format!("{x:e}")),
        Just("0".to_string()),
        Just("-0.0".to_string()),
        Just("1e400".to_string()),
        Just("1e-330".to_string()),
        Just("\"1e-3\"".to_string()),
        Just("null".to_string()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn the_sidecar_parser_never_panics_behind_a_valid_csv(
        json in proptest::collection::vec(any::<u8>(), 0..200)) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("p.csv");
        std::fs::write(&p, GOOD_CSV).unwrap();
        std::fs::write(dir.path().join("p.json"), &json).unwrap();
        let _ = crossdem::io::Packing::read(&p);
    }

    #[test]
    fn near_valid_cells_are_refused_or_usable(v in proptest::collection::vec(wild_number(), 9),
                                               orthorhombic in any::<bool>()) {
        let dir = tempfile::tempdir().unwrap();
        let json = if orthorhombic {
            format!("{{\"L\":[{},{},{}]}}", v[0], v[1], v[2])
        } else {
            format!("{{\"h\":[[{},{},{}],[{},{},{}],[{},{},{}]]}}",
                    v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8])
        };
        let p = packing(dir.path(), GOOD_CSV, &json);
        match crossdem::io::Packing::read(&p) {
            Ok(pk) => {
                prop_assert!(pk.cell.volume().is_finite() && pk.cell.volume() > 0.0);
                let d = 2.0 * pk.max_radius();
                prop_assert!(pk.cell.perpendicular_widths().iter().all(|w| *w >= 2.0 * d));
            }
            Err(e) => prop_assert!(e.to_string().contains("p.json")),
        }
    }

    #[test]
    fn the_scene_parser_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.toml");
        std::fs::write(&p, &bytes).unwrap();
        let _ = crossdem::harness::scene::Scene::read(&p);
    }

    #[test]
    fn a_scene_with_one_value_changed_is_read_or_refused_at_a_line(
        line in 0usize..60, token in prop_oneof![
            Just("-1".to_string()), Just("nan".to_string()), Just("\"x\"".to_string()),
            Just("[]".to_string()), Just("1e999".to_string()), Just("0".to_string()),
            Just("true".to_string()), any::<i64>().prop_map(|x| x.to_string()),
            any::<f64>().prop_map(|x| format!("{x:?}"))]) {
        let dir = tempfile::tempdir().unwrap();
        let p = scene(dir.path(), "s.toml", |t| {
            t.lines()
                .enumerate()
                .map(|(k, l)| match l.split_once(" = ") {
                    Some((key, _)) if k == line => format!("{key} = {token}"),
                    _ => l.to_string(),
                })
                .collect::<Vec<_>>()
                .join("\n")
        });
        match crossdem::harness::scene::Scene::read(&p) {
            Ok(s) => prop_assert!(s.validate().is_ok()),
            Err(e) => {
                let text = e.to_string();
                prop_assert!(text.starts_with(p.to_str().unwrap()), "{}", text);
                prop_assert_eq!(text.lines().count(), 1, "{}", text);
            }
        }
    }
}
