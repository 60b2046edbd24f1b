//! The README's set-up section has exactly the two marked commands that CI runs verbatim
//! (`scripts/readme-commands`), and the script refuses a README that does not.

use std::path::Path;
use std::process::{Command, Output};

/// `scripts/readme-commands --check README`.
fn check(readme: &Path) -> Output {
    Command::new("bash")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/readme-commands"))
        .arg("--check")
        .arg(readme)
        .output()
        .expect("bash runs")
}

#[test]
fn the_readme_has_the_main_job_and_the_test_command() {
    let out = check(&Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        "main\tcargo run --release -- paper --quick --out out/paper\ntest\tscripts/test\n"
    );
}

#[test]
fn a_missing_extra_or_malformed_marker_is_refused() {
    let block =
        |name: &str, cmd: &str| format!("<!-- readme-command: {name} -->\n```sh\n{cmd}\n```\n");
    let (main, test) = (block("main", "cargo run"), block("test", "scripts/test"));
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (format!("{main}text\n{test}"), true),
        (main.clone(), false),
        (format!("{test}{main}"), false),
        (
            format!("{main}{test}{}", block("bench", "cargo bench")),
            false,
        ),
        (format!("{main}{test}{test}"), false),
        (
            format!("{main}<!-- readme-command: test -->\n    scripts/test\n"),
            false,
        ),
        (
            format!("{main}<!-- readme-command: test -->\n```sh\na\nb\n```\n"),
            false,
        ),
        (
            format!("{main}<!-- readme-command:test -->\n```sh\nscripts/test\n```\n"),
            false,
        ),
    ];
    for (k, (text, ok)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("README{k}.md"));
        std::fs::write(&path, text).unwrap();
        let out = check(&path);
        assert_eq!(out.status.success(), *ok, "case {k}:\n{text}");
        if !ok {
            assert!(String::from_utf8_lossy(&out.stderr).contains("readme-commands:"));
        }
    }
}
