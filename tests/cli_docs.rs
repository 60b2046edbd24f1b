//! The README's command table against `crossdem CMD --help`: one row per command of
//! `crossdem --help`, every flag of the help in the row and no other, the same default for each
//! (numbers compared as numbers: `1e-8` is `0.00000001`), and the flags the usage line requires in
//! the row's first cell. A row lists a flag as `` `--name DEFAULT` ``, `` `--name VALUE` `` (no
//! default; VALUE any placeholder starting with a capital, `P.csv`, `DIR`) or `` `--name` `` (a
//! switch).

use std::collections::BTreeMap;
use std::process::Command;

fn help(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_crossdem"))
        .args(args)
        .arg("--help")
        .output()
        .unwrap();
    assert!(o.status.success(), "{args:?} --help failed");
    String::from_utf8(o.stdout).unwrap()
}

/// The commands listed by `crossdem --help`.
fn commands() -> Vec<String> {
    let h = help(&[]);
    let list = h.split("Commands:").nth(1).expect("a Commands: section");
    list.lines()
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(String::from)
        .collect()
}

/// A flag as the help or the README states it: `None` a switch, `Some(None)` a value without
/// default, `Some(Some(d))` a value with default `d`.
type Flags = BTreeMap<String, Option<Option<String>>>;

/// The flags of `crossdem CMD --help` and those its usage line requires.
fn help_flags(cmd: &str) -> (Flags, Vec<String>) {
    let h = help(&[cmd]);
    let usage = h.lines().find(|l| l.starts_with("Usage:")).unwrap();
    let required = usage
        .split("[OPTIONS]")
        .last()
        .unwrap()
        .split_whitespace()
        .filter(|w| w.starts_with("--"))
        .map(|w| w.trim_start_matches("--").to_string())
        .collect();
    let options = h.split("Options:").nth(1).expect("an Options: section");
    let mut flags = Flags::new();
    let mut current: Option<(String, bool)> = None;
    let mut text = String::new();
    let finish = |cur: &Option<(String, bool)>, text: &str, flags: &mut Flags| {
        if let Some((name, takes)) = cur {
            let default = text
                .split("[default: ")
                .nth(1)
                .map(|d| d.split(']').next().unwrap().to_string());
            flags.insert(name.clone(), takes.then_some(default));
        }
    };
    for line in options.lines() {
        let t = line.trim_start();
        let t = t.strip_prefix("-h, ").unwrap_or(t);
        if let Some(rest) = t.strip_prefix("--") {
            finish(&current, &text, &mut flags);
            let name: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
                .collect();
            let takes = rest[name.len()..].starts_with(" <");
            current = Some((name, takes));
            text = rest.to_string();
        } else {
            text.push(' ');
            text.push_str(t);
        }
    }
    finish(&current, &text, &mut flags);
    flags.remove("help");
    flags.remove("version");
    (flags, required)
}

/// The code spans of a table cell, each read as a flag.
fn cell_flags(cell: &str) -> Flags {
    cell.split('`')
        .skip(1)
        .step_by(2)
        .filter(|s| s.starts_with("--"))
        .map(|s| {
            let mut w = s.trim_start_matches("--").splitn(2, ' ');
            let name = w.next().unwrap().to_string();
            let value = w.next().map(|v| {
                let placeholder = v.starts_with(|c: char| c.is_ascii_uppercase());
                (!placeholder).then(|| v.to_string())
            });
            (name, value)
        })
        .collect()
}

/// Split a table row on the `|` that are not escaped.
fn cells(row: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut prev = ' ';
    for c in row.trim().trim_matches('|').chars() {
        if c == '|' && prev != '\\' {
            out.push(String::new());
        } else {
            out.last_mut().unwrap().push(c);
        }
        prev = c;
    }
    out.into_iter().map(|c| c.trim().to_string()).collect()
}

/// The README's command table: command -> (first cell, flags cell).
fn readme_rows() -> BTreeMap<String, (String, String)> {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let section = readme
        .split("\n## Commands")
        .nth(1)
        .expect("a Commands section");
    let section = section.split("\n## ").next().unwrap();
    section
        .lines()
        .filter(|l| l.starts_with("| `crossdem "))
        .map(|l| {
            let c = cells(l);
            let name = c[0]
                .trim_start_matches("`crossdem ")
                .split(['`', ' '])
                .next()
                .unwrap();
            (name.to_string(), (c[0].clone(), c[1].clone()))
        })
        .collect()
}

/// Defaults agree when equal as text, as numbers, or as comma lists of numbers.
fn same_default(a: &str, b: &str) -> bool {
    let nums = |s: &str| -> Option<Vec<f64>> {
        s.split(',').map(|x| x.trim().parse::<f64>().ok()).collect()
    };
    a == b || matches!((nums(a), nums(b)), (Some(x), Some(y)) if x == y)
}

#[test]
fn the_readme_command_table_states_every_flag_and_default_of_the_help() {
    let rows = readme_rows();
    let cmds = commands();
    assert!(cmds.len() >= 11, "commands: {cmds:?}");
    let documented: Vec<&String> = rows.keys().collect();
    let mut sorted = cmds.clone();
    sorted.sort();
    assert_eq!(
        documented,
        sorted.iter().collect::<Vec<_>>(),
        "README rows vs commands"
    );
    let mut wrong = Vec::new();
    for cmd in &cmds {
        let (head, rest) = &rows[cmd];
        let (want, required) = help_flags(cmd);
        let mut got = cell_flags(head);
        let in_head: Vec<String> = got.keys().cloned().collect();
        got.extend(cell_flags(rest));
        for r in &required {
            if !in_head.contains(r) {
                wrong.push(format!("{cmd}: required --{r} is not in the first cell"));
            }
        }
        for (name, spec) in &want {
            match (spec, got.get(name)) {
                (_, None) => wrong.push(format!("{cmd}: --{name} missing from the README")),
                (None, Some(None)) => {}
                (Some(None), Some(Some(None))) => {}
                (Some(Some(d)), Some(Some(Some(r)))) if same_default(d, r) => {}
                (s, Some(g)) => wrong.push(format!("{cmd}: --{name}: help {s:?}, README {g:?}")),
            }
        }
        for name in got.keys().filter(|n| !want.contains_key(*n)) {
            wrong.push(format!(
                "{cmd}: the README lists --{name}, the help does not"
            ));
        }
    }
    assert!(wrong.is_empty(), "README vs --help:\n{}", wrong.join("\n"));
}

#[test]
fn the_parsers_read_what_they_should() {
    let (flags, required) = help_flags("moduli");
    assert_eq!(required, ["packing"]);
    assert_eq!(flags["alpha"], Some(Some("1".into())));
    assert_eq!(flags["no-linearity"], None);
    assert_eq!(flags["threads"], Some(None));
    let row = cell_flags("`--tol 1e-8` `--out DIR` `--explain` `--method servo` `--packing P.csv`");
    assert_eq!(row["out"], Some(None));
    assert_eq!(row["packing"], Some(None));
    assert_eq!(row["explain"], None);
    assert_eq!(row["method"], Some(Some("servo".into())));
    assert!(same_default("0.00000001", "1e-8"));
    assert!(!same_default("1800", "3600"));
    assert_eq!(cells("| a `x\\|y` | b |"), ["a `x\\|y`", "b"]);
}
