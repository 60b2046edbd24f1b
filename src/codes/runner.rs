//! Running an installed reference code on an emitted directory, with a timeout, a kept log and a
//! clear error that names the apt package when the program is missing.

use super::{ReferenceCode, TestSpec};
use crate::compare::verdict::record_verdict;
use crate::compare::{Moduli, ModuliResult, Tests, SCHEMA};
use crate::io::Packing;
use crate::measure::coordination;
use anyhow::{bail, Context};
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The environment variable that names a code's executable: `CROSSDEM_LMP`, `CROSSDEM_LIGGGHTS`,
/// `CROSSDEM_YADE` (what `--lmp`, `--liggghts` and `--yade` set).
pub fn executable_var(code: &dyn ReferenceCode) -> String {
    format!("CROSSDEM_{}", code.program().to_uppercase())
}

/// The executable that runs a code: the path in its [`executable_var`] when that is set and not
/// empty, else its program name (looked up on PATH).
pub fn executable(code: &dyn ReferenceCode) -> PathBuf {
    match std::env::var_os(executable_var(code)) {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => PathBuf::from(code.program()),
    }
}

/// True when the code's executable exists: the path its variable names, or its program on PATH.
pub fn is_installed(code: &dyn ReferenceCode) -> bool {
    let exe = executable(code);
    if exe.components().count() > 1 {
        return runnable(&exe);
    }
    std::env::var_os("PATH")
        .map(|paths| std::env::split_paths(&paths).any(|d| runnable(&d.join(&exe))))
        .unwrap_or(false)
}

/// A regular file with an execute bit.
fn runnable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(path).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

/// Why a code cannot run, and the ways to make it run: one line.
pub fn not_installed(code: &dyn ReferenceCode) -> String {
    let var = executable_var(code);
    match std::env::var_os(&var) {
        Some(p) if !p.is_empty() => format!(
            "{}: {var} (or --{}) names {:?}, which is not an executable file: point it at the \
             built program",
            code.name(),
            code.program(),
            p
        ),
        _ => format!(
            "{}: not installed (`{}` is not on PATH): install it with `apt-get install -y {}`, \
             or point --{} (or {var}) at a built executable",
            code.name(),
            code.program(),
            code.apt_package(),
            code.program()
        ),
    }
}

/// The last `n` lines of a file (empty if unreadable).
pub fn tail(path: &Path, n: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

/// Run `cmd` in `dir` in its own process group, stdout and stderr to `dir/log.txt`, calling
/// `poll` with the child's pid about every 20 ms; killed (the whole group) after `timeout`, with
/// an error that shows the end of the log. `what` names the run in messages.
pub fn run_logged(
    mut cmd: Command,
    dir: &Path,
    what: &str,
    timeout: Duration,
    mut poll: impl FnMut(u32),
) -> anyhow::Result<ExitStatus> {
    let log_path = dir.join("log.txt");
    let log = std::fs::File::create(&log_path)
        .with_context(|| format!("cannot create {}", log_path.display()))?;
    cmd.current_dir(dir)
        .stdin(Stdio::null())
        .stdout(log.try_clone()?)
        .stderr(log);
    {
        use std::os::unix::process::CommandExt;
        cmd.process_group(0);
    }
    let start = Instant::now();
    let program = cmd.get_program().to_string_lossy().into_owned();
    let mut child = cmd
        .spawn()
        .with_context(|| format!("cannot start {program}"))?;
    loop {
        poll(child.id());
        if let Some(s) = child.try_wait()? {
            return Ok(s);
        }
        if start.elapsed() > timeout {
            let _ = Command::new("kill")
                .arg("-9")
                .arg(format!("-{}", child.id()))
                .status();
            let _ = child.kill();
            let _ = child.wait();
            bail!(
                "{what} timed out after {:.0} s (give it longer with --timeout); the end of its log \
                 ({}):\n{}",
                timeout.as_secs_f64(),
                log_path.display(),
                tail(&log_path, 30)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Emit, run and parse: the whole `crossdem run` for one code. The run directory keeps the input,
/// the code's log (`log.txt`) and its raw output files.
pub fn run_code(
    code: &dyn ReferenceCode,
    packing: &Packing,
    packing_path: &Path,
    spec: &TestSpec,
    dir: &Path,
    timeout: Duration,
    np: usize,
) -> anyhow::Result<ModuliResult> {
    if !is_installed(code) {
        bail!("{}", not_installed(code));
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    code.emit(packing, packing_path, spec, dir)?;
    let log_path = dir.join("log.txt");
    let start = Instant::now();
    let status = run_logged(code.command(dir, np), dir, code.name(), timeout, |_| {})?;
    let wall = start.elapsed().as_secs_f64();
    let parsed = code.parse(dir, packing, packing_path, spec);
    if !status.success() && parsed.is_err() {
        bail!(
            "{} exited with {status} and wrote no readable results; the end of its log ({}):\n{}",
            code.name(),
            log_path.display(),
            tail(&log_path, 30)
        );
    }
    let mut r = parsed.with_context(|| {
        format!(
            "cannot read the results of {} in {}",
            code.name(),
            dir.display()
        )
    })?;
    r.wall_s = wall;
    Ok(r)
}

/// Build a result from what a code measured: its contact list in the reference state, its
/// symmetric reference stress (Pa, compression positive) and its tests.
#[allow(clippy::too_many_arguments)]
pub fn assemble_result(
    code: &str,
    code_version: String,
    packing_path: &Path,
    packing: &Packing,
    contact_pairs: &[(usize, usize)],
    stress: [[f64; 3]; 3],
    tests: Tests,
    spec: &TestSpec,
    unavailable: Map<String, Value>,
    extra: Map<String, Value>,
) -> ModuliResult {
    let (z, z_nr, rattlers) = coordination(packing.len(), contact_pairs);
    let moduli = Moduli::from_tests(&tests, spec.strain);
    let reached = reached_tolerance(&tests, &extra, spec.tol);
    let mut r = ModuliResult {
        schema: SCHEMA.into(),
        code: code.into(),
        code_version,
        packing: packing_path.display().to_string(),
        n: packing.len(),
        contacts: contact_pairs.len(),
        z,
        z_no_rattlers: z_nr,
        rattlers,
        phi: packing.phi(),
        pressure: (stress[0][0] + stress[1][1] + stress[2][2]) / 3.0,
        stress,
        alpha: spec.alpha,
        friction: spec.friction,
        strain: spec.strain,
        tests,
        moduli,
        wall_s: 0.0,
        unavailable,
        extra,
    };
    spec.record(&mut r.extra);
    record_verdict(&mut r, reached, Vec::new());
    r
}

/// Whether a code's relaxations reached `tol`: its own top-level `converged` where it gives one,
/// else every test's `converged`, else every test's residual below `tol`.
fn reached_tolerance(tests: &Tests, extra: &Map<String, Value>, tol: f64) -> bool {
    if let Some(c) = extra.get("converged").and_then(|v| v.as_bool()) {
        return c;
    }
    [&tests.uniaxial, &tests.pure_shear, &tests.biaxial]
        .iter()
        .filter_map(|t| t.as_ref())
        .all(
            |t| match t.extra.get("converged").and_then(|v| v.as_bool()) {
                Some(c) => c,
                None => t.residual < tol,
            },
        )
}
