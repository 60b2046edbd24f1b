//! Running an installed reference code on an emitted directory, with a timeout, a kept log and a
//! clear error that names the apt package when the program is missing.

use super::{Job, ReferenceCode, TestSpec};
use crate::compare::verdict::record_verdict;
use crate::compare::{Moduli, ModuliResult, Tests, SCHEMA};
use crate::io::{InputError, Packing};
use crate::measure::coordination_in;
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

/// How LAMMPS and LIGGGHTS are started: the words put before the program (`mpirun
/// --allow-run-as-root -np 4`, `srun -n 64`, `mpiexec -f hosts -n 64`), none for a serial run.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Launcher {
    words: Vec<String>,
}

impl Launcher {
    /// The default: `mpirun --allow-run-as-root -np N` for `np` > 1, none for one process.
    pub fn mpirun(np: usize) -> Launcher {
        if np <= 1 {
            return Launcher::default();
        }
        let words = ["mpirun", "--allow-run-as-root", "-np", &np.to_string()];
        Launcher {
            words: words.iter().map(|w| w.to_string()).collect(),
        }
    }

    /// `--launcher CMD`: words split as a shell splits them (single and double quotes, backslash);
    /// an empty CMD runs the program alone.
    pub fn parse(s: &str) -> Result<Launcher, InputError> {
        let mut words = Vec::new();
        let mut word: Option<String> = None;
        let mut quote = None;
        let mut chars = s.chars();
        while let Some(c) = chars.next() {
            match (quote, c) {
                (None, c) if c.is_whitespace() => words.extend(word.take()),
                (None, '\\') | (Some('"'), '\\') => match chars.next() {
                    Some(n) => word.get_or_insert_with(String::new).push(n),
                    None => return Err(InputError::flag("--launcher", "ends with a backslash")),
                },
                (None, '\'' | '"') => {
                    quote = Some(c);
                    word.get_or_insert_with(String::new);
                }
                (Some(q), c) if c == q => quote = None,
                (_, c) => word.get_or_insert_with(String::new).push(c),
            }
        }
        if quote.is_some() {
            return Err(InputError::flag(
                "--launcher",
                format!("unclosed quote in {s:?}"),
            ));
        }
        words.extend(word);
        Ok(Launcher { words })
    }

    /// `--launcher CMD` when given, else the default for `--np` ([`Launcher::mpirun`]).
    pub fn from_flags(launcher: Option<&str>, np: usize) -> Result<Launcher, InputError> {
        match launcher {
            Some(s) => Launcher::parse(s),
            None => Ok(Launcher::mpirun(np)),
        }
    }

    /// The command that starts `program` under this launcher.
    pub fn command(&self, program: &Path) -> Command {
        match self.words.split_first() {
            Some((first, rest)) => {
                let mut c = Command::new(first);
                c.args(rest).arg(program);
                c
            }
            None => Command::new(program),
        }
    }
}

/// A word as a POSIX shell reads it back: bare when it holds only safe characters, else in single
/// quotes.
fn shell_word(w: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c);
    if !w.is_empty() && w.chars().all(safe) {
        w.to_string()
    } else {
        format!("'{}'", w.replace('\'', "'\\''"))
    }
}

/// The file that reruns a run directory by hand (or through a batch queue: `sbatch run.sh`).
pub const RUN_SCRIPT: &str = "run.sh";

/// Write `dir/run.sh`: `#!/bin/sh` and one line that runs `cmd` in the directory with its output
/// in `log.txt`, as crossdem runs it.
pub fn write_run_script(dir: &Path, cmd: &Command) -> std::io::Result<()> {
    let mut words = vec![shell_word(&cmd.get_program().to_string_lossy())];
    words.extend(cmd.get_args().map(|a| shell_word(&a.to_string_lossy())));
    let text = format!(
        "#!/bin/sh\ncd \"$(dirname \"$0\")\" && exec {} >log.txt 2>&1\n",
        words.join(" ")
    );
    let path = dir.join(RUN_SCRIPT);
    crate::io::write_atomic(&path, text.as_bytes())?;
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))
}

/// Emit, run and parse: the whole `crossdem run` for one code. The run directory keeps the input,
/// the code's log (`log.txt`), its raw output files and `run.sh`; LAMMPS and LIGGGHTS start under
/// `launcher`.
pub fn run_code(
    code: &dyn ReferenceCode,
    packing: &Packing,
    packing_path: &Path,
    spec: &TestSpec,
    dir: &Path,
    timeout: Duration,
    launcher: &Launcher,
) -> anyhow::Result<ModuliResult> {
    if !is_installed(code) {
        bail!("{}", not_installed(code));
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let job = Job {
        packing,
        packing_path,
        spec,
    };
    code.emit(&job, dir)?;
    let cmd = code.command(dir, launcher);
    write_run_script(dir, &cmd)
        .with_context(|| format!("cannot write {}", dir.join(RUN_SCRIPT).display()))?;
    let log_path = dir.join("log.txt");
    let start = Instant::now();
    let status = run_logged(cmd, dir, code.name(), timeout, |_| {})?;
    let wall = start.elapsed().as_secs_f64();
    let parsed = code.parse(dir, &job);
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
    let dim = packing.dim();
    let (z, z_nr, rattlers) = coordination_in(packing.len(), contact_pairs, dim);
    let moduli = Moduli::from_tests_in(&tests, spec.strain, dim);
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
        pressure: if dim == 2 {
            (stress[0][0] + stress[1][1]) / 2.0
        } else {
            (stress[0][0] + stress[1][1] + stress[2][2]) / 3.0
        },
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
    if dim == 2 {
        r.extra.insert("dim".into(), 2.into());
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_launcher_is_split_as_a_shell_splits_it_and_written_back_the_same() {
        let l = Launcher::parse(r#"srun -n 64 --export="A B" 'x y'\ z"#).unwrap();
        assert_eq!(l.words, ["srun", "-n", "64", "--export=A B", "x y z"]);
        assert_eq!(Launcher::parse("  ").unwrap(), Launcher::default());
        assert_eq!(Launcher::mpirun(1), Launcher::default());
        assert_eq!(
            Launcher::from_flags(None, 4).unwrap().words,
            ["mpirun", "--allow-run-as-root", "-np", "4"]
        );
        assert!(Launcher::parse("srun 'oops").is_err());
        let c = l.command(Path::new("lmp"));
        let words: Vec<String> = std::iter::once(c.get_program())
            .chain(c.get_args())
            .map(|w| shell_word(&w.to_string_lossy()))
            .collect();
        let back = Launcher::parse(&words.join(" ")).unwrap();
        assert_eq!(back.words, [&l.words[..], &["lmp".to_string()]].concat());
    }
}
