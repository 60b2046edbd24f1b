//! The packing formats of the codes (`docs/formats.md`): a packing converted to every format and
//! back is the same packing bit for bit; files LAMMPS itself writes (`write_data`, `write_dump`)
//! give the same `moduli` result as the CSV they came from; bad files exit 2 naming file, line and
//! field, writing nothing; and the output-folder lock refuses a second process at once but not
//! after the first was killed.

use crossdem::io::{read_any, Packing, PackingFile, ReadOptions};
use std::path::{Path, PathBuf};
mod common;

use common::cli::succeeded;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn crossdem() -> Command {
    Command::new(env!("CARGO_BIN_EXE_crossdem"))
}

/// Run crossdem; (exit code, stdout, stderr).
fn run(args: &[&str]) -> (i32, String, String) {
    let o = crossdem().args(args).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn ok(args: &[&str]) -> String {
    let (code, out, err) = run(args);
    assert_eq!(code, 0, "{args:?} failed: {err}");
    out
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Grains and cell equal bit for bit (metadata aside).
fn same(a: &Packing, b: &Packing, what: &str) {
    assert_eq!(a.ids, b.ids, "{what}: ids");
    assert_eq!(a.radius, b.radius, "{what}: radii");
    assert_eq!(a.pos, b.pos, "{what}: positions");
    assert_eq!(a.cell, b.cell, "{what}: cell");
}

/// A triclinic packing in LAMMPS's restricted form: random500 with b and c tilted.
fn triclinic(dir: &Path) -> PathBuf {
    let mut p = Packing::read(&root().join("reference_inputs/packings/random500.csv")).unwrap();
    let l = p.cell.matrix()[(0, 0)];
    p.cell = crossdem::space::Cell::from_vectors([
        [l, 0.0, 0.0],
        [0.1 * l, l, 0.0],
        [-0.07 * l, 0.03 * l, l],
    ])
    .unwrap();
    let path = dir.join("tri.csv");
    p.write(&path).unwrap();
    path
}

#[test]
fn every_format_round_trips_bit_for_bit() {
    let d = tempfile::tempdir().unwrap();
    let packings = [
        root().join("reference_inputs/packings/fcc.csv"),
        root().join("reference_inputs/packings/random500.csv"),
        triclinic(d.path()),
    ];
    for (k, csv) in packings.iter().enumerate() {
        let original = Packing::read(csv).unwrap();
        for (to, ext) in [
            ("lammps-data", "data"),
            ("lammps-dump", "dump"),
            ("yade-text", "txt"),
            ("extxyz", "xyz"),
        ] {
            let file = d.path().join(format!("p{k}.{ext}"));
            ok(&["convert", s(csv), "--to", to, "--out", s(&file)]);
            let back = d.path().join(format!("back{k}_{ext}.csv"));
            // format sniffed from the content, written as CSV from the extension
            ok(&["convert", s(&file), "--out", s(&back)]);
            let got = Packing::read(&back).unwrap();
            let what = format!("{} -> {to} -> csv", csv.display());
            if to == "lammps-dump" && !original.cell.is_orthorhombic() {
                // a triclinic dump's bounds are the bounding box: lengths go through (l + m) - m
                same_but_cell(&original, &got, &what);
            } else {
                same(&original, &got, &what);
            }
        }
    }
}

/// Grains exact, cell within two ulps (a triclinic dump's bounding box).
fn same_but_cell(a: &Packing, b: &Packing, what: &str) {
    assert_eq!(a.ids, b.ids, "{what}: ids");
    assert_eq!(a.radius, b.radius, "{what}: radii");
    assert_eq!(a.pos, b.pos, "{what}: positions");
    let (ha, hb) = (a.cell.matrix(), b.cell.matrix());
    for (x, y) in ha.iter().zip(hb.iter()) {
        assert!(
            (x - y).abs() <= 2.0 * f64::EPSILON * x.abs(),
            "{what}: cell {x:e} vs {y:e}"
        );
    }
}

/// `v` without the keys that name the file or measure time (`packing`, `wall_s`, `factor_s`).
fn strip(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            for k in ["packing", "wall_s", "factor_s"] {
                m.remove(k);
            }
            m.values_mut().for_each(strip);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
        _ => {}
    }
}

/// The moduli result without what names the file or measures time.
fn moduli(packing: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "moduli",
        "--packing",
        s(packing),
        "--relax",
        "exact",
        "--strain",
        "1e-6",
    ];
    args.extend_from_slice(extra);
    let mut v: serde_json::Value = serde_json::from_str(&ok(&args)).unwrap();
    strip(&mut v);
    v
}

/// Run a reference code's `program` (or the executable its `CROSSDEM_<PROGRAM>` names) with
/// `args` in `dir`; it must succeed.
fn run_code_program(program: &str, args: &[&str], dir: &Path) {
    let var = format!("CROSSDEM_{}", program.to_uppercase());
    let exe = std::env::var(var).unwrap_or_else(|_| program.into());
    let o = Command::new(&exe)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {exe} (this test needs it): {e}"));
    let out = String::from_utf8_lossy(&o.stdout) + String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{exe} failed: {out}");
}

/// Emit crossdem's LAMMPS deck of `csv` into `dir`, then run `lmp` there on an input that reads
/// its data file and goes on with `commands` (LAMMPS writing the packing, not crossdem).
fn lammps_rewrites(csv: &Path, dir: &Path, commands: &str) {
    ok(&[
        "emit",
        "--code",
        "lammps",
        "--packing",
        s(csv),
        "--out",
        s(dir),
    ]);
    let input = format!(
        "units si\natom_style sphere\nboundary p p p\nread_data packing.data\n{commands}\n"
    );
    std::fs::write(dir.join("in.write"), input).unwrap();
    run_code_program("lmp", &["-in", "in.write", "-log", "none"], dir);
}

/// `lmp` reads the data file crossdem emits for LAMMPS and writes it back with `write_data`
/// (positions `%-1.16e`, 17 digits) and `write_dump` (`%.17g`): both give the CSV's moduli bit
/// for bit.
#[test]
fn files_lammps_writes_give_the_csvs_moduli() {
    let d = tempfile::tempdir().unwrap();
    let csv = root().join("reference_inputs/packings/random500.csv");
    let deck = d.path().join("deck");
    lammps_rewrites(
        &csv,
        &deck,
        "write_data lammps.data\n\
         write_dump all custom lammps.dump id type radius x y z modify format float %.17g",
    );
    let want = moduli(&csv, &[]);
    for (file, from) in [
        ("lammps.data", "lammps-data"),
        ("lammps.dump", "lammps-dump"),
    ] {
        let path = deck.join(file);
        let got = moduli(&path, &["--from", from]);
        assert_eq!(got, want, "moduli of LAMMPS's {file} differ from the CSV's");
    }
}

/// Each bad file: `convert` exits 2 with one line naming the file, line and field, and writes
/// nothing.
#[test]
fn bad_files_name_file_line_and_field_and_write_nothing() {
    let d = tempfile::tempdir().unwrap();
    let data_head = "LAMMPS data\n\n2 atoms\n1 atom types\n0 1e-3 xlo xhi\n0 1e-3 ylo yhi\n";
    let dump_head = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\n";
    let bounds = "ITEM: BOX BOUNDS pp pp pp\n0 1e-3\n0 1e-3\n0 1e-3\n";
    let cases: Vec<(&str, String, Vec<&str>, &str)> = vec![
        (
            "a.data",
            format!("{data_head}0 1e-3 zlo zhi\n\nAtoms # sphere\n\n1 1 2e-4 2500 1e-4 1e-4 1e-4\n2 1 2e-4 2500 5e-4\n"),
            vec![],
            "a.data:12: field `record`: 5 values, expected 7",
        ),
        (
            "b.data",
            format!("{data_head}\nAtoms # sphere\n\n1 1 2e-4 2500 1e-4 1e-4 1e-4\n"),
            vec![],
            "b.data: field `zlo zhi`: missing box",
        ),
        (
            "c.data",
            format!("{data_head}0 1e-3 zlo zhi\n\nAtoms # sphere\n\n1 1 2e-4 2500 1e-4 1e-4 1e-4\n2 1 -2e-4 2500 5e-4 1e-4 1e-4\n"),
            vec![],
            "c.data:12: field `diameter`: radius must be > 0",
        ),
        (
            "d.dump",
            format!("{dump_head}{bounds}ITEM: ATOMS id radius x y z\n1 1e-4 1e-4 1e-4 1e-4\n1 1e-4 5e-4 1e-4 1e-4\n"),
            vec![],
            "d.dump:11: field `id`: duplicate id 1 (first at line 10)",
        ),
        (
            "e.dump",
            format!("{dump_head}ITEM: ATOMS id radius x y z\n1 1e-4 1e-4 1e-4 1e-4\n2 1e-4 5e-4 1e-4 1e-4\n"),
            vec![],
            "e.dump:1: field `BOX BOUNDS`: missing box",
        ),
        (
            "f.dump",
            format!("{dump_head}{bounds}ITEM: ATOMS id radius x y z\n1 1e-4 1e-4 1e-4 1e-4\n2 1e-4 5e-4 1e-4 1e-4\n"),
            vec!["--frame", "3"],
            "field `--frame`: frame 3 does not exist",
        ),
        (
            "g.txt",
            "#format x_y_z_r\n1e-4 1e-4 1e-4 1e-4\n5e-4 1e-4 1e-4 1e-4\n".into(),
            vec![],
            "g.txt: field `cell`: missing box",
        ),
        (
            "h.txt",
            "#format x_y_z_r\n1e-4 1e-4 1e-4 1e-4\n5e-4 1e-4 1e-4 0\n".into(),
            vec!["--cell", "1e-3,1e-3,1e-3"],
            "h.txt:3: field `r`: radius must be > 0",
        ),
        (
            "i.xyz",
            "2\nProperties=species:S:1:pos:R:3:radius:R:1\nX 1e-4 1e-4 1e-4 1e-4\nX 5e-4 1e-4 1e-4 1e-4\n".into(),
            vec![],
            "i.xyz:2: field `Lattice`: missing box",
        ),
        (
            "j.xyz",
            "2\nLattice=\"1e-3 0 0 0 1e-3 0 0 0 1e-3\" Properties=species:S:1:pos:R:3:radius:R:1\nX 1e-4 1e-4 1e-4\nX 5e-4 1e-4 1e-4 1e-4\n".into(),
            vec![],
            "j.xyz:3: field `record`: 4 values, expected 5",
        ),
    ];
    for (name, text, flags, needle) in cases {
        let file = d.path().join(name);
        std::fs::write(&file, text).unwrap();
        let out = d.path().join("out.csv");
        let mut args = vec!["convert", s(&file), "--out", s(&out)];
        args.extend(flags);
        let (code, _, err) = run(&args);
        assert_eq!(code, 2, "{name}: exit {code}: {err}");
        assert!(
            err.contains(needle),
            "{name}: {err:?} does not contain {needle:?}"
        );
        assert_eq!(
            err.trim().lines().count(),
            1,
            "{name}: one line expected: {err:?}"
        );
        assert!(
            !out.exists() && !d.path().join("out.json").exists(),
            "{name}: wrote output"
        );
        // the library reader says the same
        let opts = ReadOptions {
            frame: (name == "f.dump").then_some(3),
            cell: (name == "h.txt")
                .then(|| crossdem::io::formats::parse_cell("1e-3,1e-3,1e-3").unwrap()),
            ..Default::default()
        };
        assert!(read_any(&file, &opts).is_err(), "{name}: read");
    }
}

/// Wait until the lock file of `dir` names `pid`.
fn wait_for_lock(dir: &Path, pid: u32) {
    let start = Instant::now();
    let file = dir.join(".crossdem.lock");
    while !std::fs::read_to_string(&file).is_ok_and(|t| t.starts_with(&format!("pid {pid} "))) {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no lock by pid {pid}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A preparation long enough (a few seconds) to be caught holding its folder.
fn prepare_args(dir: &Path) -> Vec<&str> {
    vec![
        "prepare",
        "--n",
        "400",
        "--pressure",
        "1e5",
        "--out",
        s(dir),
    ]
}

fn prepare_into(dir: &Path) -> std::process::Child {
    crossdem()
        .args(prepare_args(dir))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn a_second_process_is_refused_and_a_killed_one_does_not_block() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("shared");
    let mut first = prepare_into(&out);
    wait_for_lock(&out, first.id());
    for args in [
        prepare_args(&out),
        vec!["validate", "--codes", "none", "--out", s(&out)],
    ] {
        let (code, _, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: exit {code}: {err}");
        let holder = format!("in use by pid {} on", first.id());
        assert!(err.contains(s(&out)) && err.contains(&holder), "{err}");
    }
    first.kill().unwrap();
    first.wait().unwrap();
    let mut third = prepare_into(&out);
    wait_for_lock(&out, third.id());
    third.kill().unwrap();
    third.wait().unwrap();
}

/// The one line of the first fenced block of `lang` in the README's section `title`.
fn readme_line(title: &str, lang: &str) -> String {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let section = readme
        .split(&format!("\n## {title}\n"))
        .nth(1)
        .unwrap_or_else(|| panic!("README has no section {title:?}"));
    let block = section
        .split(&format!("```{lang}\n"))
        .nth(1)
        .unwrap_or_else(|| panic!("section {title:?} has no ```{lang} block"));
    let lines: Vec<&str> = block.split("```").next().unwrap().lines().collect();
    assert_eq!(
        lines.len(),
        1,
        "the ```{lang} block of {title:?} is one line"
    );
    lines[0].to_string()
}

/// "Checking your own simulation" as the README writes it: LAMMPS writes the dump with the
/// README's `write_dump` line (here of the FCC packing's emitted data file), then the README's
/// `validate` line runs verbatim and every check passes.
#[test]
fn the_readmes_own_simulation_commands_work_as_written() {
    let title = "Checking your own simulation";
    let (write_dump, validate) = (readme_line(title, "lammps"), readme_line(title, "sh"));
    let d = tempfile::tempdir().unwrap();
    let csv = root().join("reference_inputs/packings/fcc.csv");
    lammps_rewrites(&csv, d.path(), &write_dump);
    let bin = Path::new(env!("CARGO_BIN_EXE_crossdem")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let o = Command::new("bash")
        .args(["-c", &validate])
        .env("PATH", path)
        .current_dir(d.path())
        .output()
        .unwrap();
    succeeded(&o);
    assert!(d.path().join("out/mine/report.md").is_file());
}

/// `run --launcher` starts LAMMPS under the launcher, and `run.sh` runs the same line again by
/// hand: the launcher here is a shell that leaves a mark before it execs the program.
#[test]
fn run_starts_the_code_under_the_launcher_and_run_sh_reruns_it() {
    let d = tempfile::tempdir().unwrap();
    let csv = root().join("reference_inputs/packings/fcc.csv");
    let out = d.path().join("run");
    let launcher = r#"sh -c 'echo launched >> mark.txt; exec "$0" "$@"'"#;
    let args = [
        "run",
        "--code",
        "lammps",
        "--packing",
        s(&csv),
        "--strain",
        "1e-6",
    ];
    ok(&[&args[..], &["--launcher", launcher, "--out", s(&out)]].concat());
    assert_eq!(
        std::fs::read_to_string(out.join("mark.txt")).unwrap(),
        "launched\n"
    );
    let script = std::fs::read_to_string(out.join("run.sh")).unwrap();
    assert!(
        script.starts_with("#!/bin/sh\n") && script.lines().count() == 2,
        "{script}"
    );
    std::fs::remove_file(out.join("results.txt")).unwrap();
    let o = Command::new("sh").arg(out.join("run.sh")).output().unwrap();
    assert!(
        o.status.success(),
        "run.sh: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(out.join("mark.txt")).unwrap(),
        "launched\nlaunched\n"
    );
    assert!(
        out.join("results.txt").is_file(),
        "run.sh did not rerun LAMMPS"
    );
}

/// LAMMPS's own files of a triclinic packing, whose grains LAMMPS wraps into the tilted box: a
/// data file (image flags), a dump of scaled positions with image flags and diameters, and one of
/// unwrapped positions, all in a shuffled column order. Each reads back to the CSV's cell (the
/// dump's through its bounding box) and positions (to rounding: LAMMPS wrapped and crossdem
/// unwrapped them).
#[test]
fn lammps_triclinic_files_read_back_the_cell_and_the_grains() {
    let d = tempfile::tempdir().unwrap();
    let csv = triclinic(d.path());
    let deck = d.path().join("deck");
    lammps_rewrites(
        &csv,
        &deck,
        "write_data tri.data\n\
         write_dump all custom scaled.dump ix zs id iy diameter xs iz ys modify format float %.17g\n\
         write_dump all custom unwrapped.dump yu radius id xu zu modify format float %.17g",
    );
    let want = Packing::read(&csv).unwrap();
    let l = want.cell.matrix()[(0, 0)];
    for file in ["tri.data", "scaled.dump", "unwrapped.dump"] {
        let got = read_any(&deck.join(file), &ReadOptions::default()).unwrap();
        assert_eq!(got.ids, want.ids, "{file}");
        assert_eq!(got.radius, want.radius, "{file}");
        for (x, y) in got.cell.matrix().iter().zip(want.cell.matrix().iter()) {
            assert!(
                (x - y).abs() <= 2.0 * f64::EPSILON * l,
                "{file}: cell {x:e} vs {y:e}"
            );
        }
        let worst = (0..want.len())
            .map(|i| (got.pos[i] - want.pos[i]).amax())
            .fold(0.0, f64::max);
        assert!(worst < 1e-12 * l, "{file}: positions off by {worst:e} m");
    }
}

/// YADE's own `export.textExt` of a packing, with the cell in its comment as `docs/formats.md`
/// shows: read back with ids in body order, the cell exact, and positions and radii to YADE's
/// six digits (`%g`).
#[test]
fn a_yade_export_reads_back_to_six_digits() {
    let d = tempfile::tempdir().unwrap();
    let csv = root().join("reference_inputs/packings/random500.csv");
    let script = format!(
        "import csv, json\nfrom yade import export\n\
         L = json.load(open({json:?}))['L']\nO.periodic = True\nO.cell.setBox(*L)\n\
         for row in csv.DictReader(open({csv:?})):\n\
         \x20   O.bodies.append(sphere([float(row[k]) for k in 'xyz'], float(row['r'])))\n\
         export.textExt('yade.txt', 'x_y_z_r', comment='cell %r %r %r' % tuple(O.cell.size))\n",
        json = s(&csv.with_extension("json")),
        csv = s(&csv),
    );
    std::fs::write(d.path().join("export.py"), script).unwrap();
    run_code_program("yade", &["-j1", "-n", "-x", "export.py"], d.path());
    let want = Packing::read(&csv).unwrap();
    let got = read_any(&d.path().join("yade.txt"), &ReadOptions::default()).unwrap();
    assert_eq!(got.ids, want.ids);
    assert_eq!(got.cell, want.cell);
    for i in 0..want.len() {
        assert!((got.radius[i] / want.radius[i] - 1.0).abs() < 1e-6);
        assert!((got.pos[i] - want.pos[i]).amax() <= 5e-6 * want.pos[i].amax());
    }
}

/// LIGGGHTS's own `write_dump` of a packing (positions `%.17g`) holds the box only to six digits
/// (`%g`); with the exact cell given by `--cell` the dump gives the CSV's moduli bit for bit.
#[test]
fn a_liggghts_dump_with_its_cell_given_gives_the_csvs_moduli() {
    let d = tempfile::tempdir().unwrap();
    let csv = root().join("reference_inputs/packings/random500.csv");
    ok(&[
        "emit",
        "--code",
        "liggghts",
        "--packing",
        s(&csv),
        "--out",
        s(d.path()),
    ]);
    let input = "atom_style granular\natom_modify map array\nboundary p p p\nnewton off\n\
                 communicate single vel yes\nunits si\nread_data packing.data\n\
                 write_dump all custom liggghts.dump id type x y z radius \
                 modify format \"%d %d %.17g %.17g %.17g %.17g\"\n";
    std::fs::write(d.path().join("in.write"), input).unwrap();
    run_code_program("liggghts", &["-in", "in.write", "-log", "none"], d.path());
    let dump = d.path().join("liggghts.dump");
    let want = Packing::read(&csv).unwrap();
    let l = want.cell.matrix()[(0, 0)];
    let bare = read_any(&dump, &ReadOptions::default()).unwrap();
    assert_eq!(bare.pos, want.pos);
    let lb = bare.cell.matrix()[(0, 0)];
    assert!(
        lb != l && (lb / l - 1.0).abs() < 5e-6,
        "box {lb:e} vs {l:e}"
    );
    let cell = format!("{l:e},{l:e},{l:e}");
    assert_eq!(moduli(&dump, &["--cell", &cell]), moduli(&csv, &[]));
}
