//! Bad input: every case exits with code 2 and one line naming the file, line and field, without
//! a panic and without writing anything; the packing parser never panics on arbitrary bytes.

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
        expect_error(
            &[
                "moduli",
                "--packing",
                p.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            needle,
        );
        assert!(!out.exists(), "nothing may be written for {needle}");
    }
}

#[test]
fn out_of_range_flags_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let p = packing(dir.path(), GOOD_CSV, GOOD_JSON);
    let ps = p.to_str().unwrap();
    expect_error(
        &["moduli", "--packing", ps, "--alpha=-1"],
        "field `--alpha`",
    );
    expect_error(
        &["moduli", "--packing", ps, "--friction=-0.1"],
        "field `--friction`",
    );
    expect_error(
        &["moduli", "--packing", ps, "--strain", "0.1"],
        "field `--strain`",
    );
    expect_error(
        &["moduli", "--packing", ps, "--strain", "abc"],
        "field `--strain`",
    );
    expect_error(
        &["moduli", "--packing", ps, "--tol", "nan"],
        "field `--tol`",
    );
    expect_error(
        &["moduli", "--packing", ps, "--dt-factor", "1.5"],
        "stable limit",
    );
    expect_error(
        &["moduli", "--packing", ps, "--relax", "magic"],
        "field `--relax`",
    );
    expect_error(
        &["moduli", "--packing", ps, "--damping", "local:1.5"],
        "field `--damping`",
    );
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
    let p = crossdem::protocol::lattice::fcc(3, 1e-4, 1e-4);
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
