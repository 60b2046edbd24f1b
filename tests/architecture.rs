//! The house rules of `docs/architecture.md`, checked on the source tree: the layers import only
//! downward, the engine crate depends on no other crate of the project, and no source file or
//! function outgrows the size limits.

use std::fs;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every `.rs` file below `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())) {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The lines (numbered from 1) of `text` that name one of `forbidden` (comments skipped).
fn lines_naming(text: &str, forbidden: &[&str]) -> Vec<(usize, String)> {
    text.lines()
        .enumerate()
        .filter(|(_, line)| {
            let code = line.split("//").next().unwrap_or("");
            forbidden.iter().any(|m| code.contains(m))
        })
        .map(|(n, line)| (n + 1, line.trim().to_string()))
        .collect()
}

/// The lines of `dir`'s sources that name one of `forbidden` (comments skipped).
fn imports_of(dir: &str, forbidden: &[&str]) -> Vec<String> {
    let mut hits = Vec::new();
    for f in rust_files(&root().join(dir)) {
        let text = fs::read_to_string(&f).unwrap();
        for (n, line) in lines_naming(&text, forbidden) {
            hits.push(format!("{}:{n}: {line}", f.display()));
        }
    }
    hits
}

/// What only the command line may do: print, and draw progress bars.
const PRINTING: [&str; 5] = ["eprintln!", "println!", "eprint!", "print!", "indicatif"];

#[test]
fn nothing_below_the_command_line_prints() {
    let mut hits = Vec::new();
    for dir in [
        "crates/engine/src",
        "src/protocol",
        "src/harness",
        "src/codes",
        "src/io",
    ] {
        hits.extend(imports_of(dir, &PRINTING));
    }
    assert!(
        hits.is_empty(),
        "printing below the command line (report through crossdem_engine::progress::Progress):\n{}",
        hits.join("\n")
    );
}

#[test]
fn the_print_check_sees_a_print() {
    let text = "fn f() {\n    // eprintln! in a comment is fine\n    eprintln!(\"x\");\n}\n\
                use indicatif::ProgressBar;\nfn g() { print!(\"y\") }\n";
    let lines: Vec<usize> = lines_naming(text, &PRINTING)
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    assert_eq!(lines, [3, 5, 6]);
}

#[test]
fn layers_import_only_downward() {
    let rules: [(&str, &[&str]); 4] = [
        (
            "src/codes",
            &["crate::protocol", "crate::harness", "crate::cli"],
        ),
        ("src/protocol", &["crate::harness", "crate::cli"]),
        (
            "src/io",
            &[
                "crate::protocol",
                "crate::harness",
                "crate::cli",
                "crate::codes",
            ],
        ),
        ("src/harness", &["crate::cli"]),
    ];
    let mut hits = Vec::new();
    for (dir, forbidden) in rules {
        hits.extend(imports_of(dir, forbidden));
    }
    assert!(hits.is_empty(), "upward imports:\n{}", hits.join("\n"));
}

#[test]
fn the_engine_crate_depends_on_no_other_crate_of_the_project() {
    let manifest = fs::read_to_string(root().join("crates/engine/Cargo.toml")).unwrap();
    assert!(
        !manifest.contains("path ="),
        "crates/engine/Cargo.toml has a path dependency:\n{manifest}"
    );
    let hits = imports_of("crates/engine/src", &["crossdem::", "crossdem_compare"]);
    assert!(
        hits.is_empty(),
        "the engine names the harness:\n{}",
        hits.join("\n")
    );
}

/// Functions longer than `limit` lines in `text`: a `fn` line, then up to the line where its
/// braces balance again.
fn long_functions(text: &str, limit: usize) -> Vec<(usize, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (start, line) in lines.iter().enumerate() {
        let t = line.trim_start();
        let is_fn = ["fn ", "pub fn ", "pub(crate) fn ", "pub(super) fn "]
            .iter()
            .any(|p| t.starts_with(p));
        if !is_fn || t.ends_with(';') {
            continue;
        }
        let mut depth = 0i64;
        let mut opened = false;
        for (k, l) in lines.iter().enumerate().skip(start) {
            let code = l.split("//").next().unwrap_or("");
            for c in code.chars() {
                match c {
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => depth -= 1,
                    _ => {}
                }
            }
            if opened && depth == 0 {
                let len = k - start + 1;
                if len > limit {
                    out.push((start + 1, len));
                }
                break;
            }
            if !opened && code.trim_end().ends_with(';') {
                break;
            }
        }
    }
    out
}

#[test]
fn no_source_file_over_600_lines_and_no_function_over_120() {
    let mut bad = Vec::new();
    for dir in ["src", "compare/src", "crates/engine/src", "python/src"] {
        for f in rust_files(&root().join(dir)) {
            let text = fs::read_to_string(&f).unwrap();
            let n = text.lines().count();
            if n > 600 {
                bad.push(format!("{}: {n} lines", f.display()));
            }
            for (line, len) in long_functions(&text, 120) {
                bad.push(format!("{}:{line}: a function of {len} lines", f.display()));
            }
        }
    }
    assert!(bad.is_empty(), "over the limits:\n{}", bad.join("\n"));
}

#[test]
fn the_function_measure_sees_a_long_function() {
    let body: String = (0..130).map(|i| format!("    let x{i} = {i};\n")).collect();
    let text = format!("fn short() {{\n}}\n\npub fn long() {{\n{body}}}\n");
    assert_eq!(long_functions(&text, 120), vec![(4, 132)]);
}
