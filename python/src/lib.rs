//! `crossdem._native`: the Rust half of the `crossdem` Python package. Every call goes through
//! the command line's own code (its clap flag structs, checks and entry points in
//! `crossdem::cli`), so the numbers, the defaults and the error messages are the command's. The
//! Python half (`python/crossdem/__init__.py`) turns keyword arguments into flags and the
//! results into numpy arrays and dicts.
//!
//! Long calls run on a worker thread with the GIL released; the calling thread wakes every 50 ms
//! to check for signals (Ctrl-C raises `KeyboardInterrupt` at once) and, about once a second, to
//! call the progress callback, if one was given, with the command's name and the seconds so far.

use clap::{Args, Command, FromArgMatches};
use crossdem::cli::common::{usage_error, Failed as CliFailed};
use crossdem::cli::{moduli_cmd, prepare_cmd, validate_cmd};
use crossdem::io::{InputError, Packing, PackingFile};
use crossdem::space::Cell;
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::ffi;
use pyo3::prelude::*;
use pyo3::types::{PyCFunction, PyTuple};
use pyo3::IntoPyObjectExt;
use std::ffi::CStr;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::{Duration, Instant};

create_exception!(
    crossdem,
    CrossdemError,
    PyRuntimeError,
    "A command that could not do its job (the command line's exit 2 that is not bad input)."
);
create_exception!(
    crossdem,
    Failed,
    PyRuntimeError,
    "A command that ran and whose result is a failure (the command line's exit 1)."
);

/// A packing as plain columns (the Python side makes numpy arrays of them): ids, positions, radii,
/// the cell vectors (rows) and the sidecar's other keys as JSON text.
type Columns = (Vec<u64>, Vec<[f64; 3]>, Vec<f64>, [[f64; 3]; 3], String);

/// A command line error as the Python exception of the same meaning: bad input (exit 2 with an
/// [`InputError`]) is `ValueError`, a failed result (exit 1) `Failed`, anything else
/// `CrossdemError`; the message is the one the command prints after `crossdem: error:`.
fn py_error(e: anyhow::Error) -> PyErr {
    let message = format!("{e:#}");
    if e.downcast_ref::<InputError>().is_some() {
        PyValueError::new_err(message)
    } else if e.downcast_ref::<CliFailed>().is_some_and(|f| f.code == 1) {
        Failed::new_err(message)
    } else {
        CrossdemError::new_err(message)
    }
}

/// Parse the flags of command `name` (without the command itself) into its clap struct: the
/// command line's defaults and its messages for a bad flag (as `ValueError`).
fn parse<T: Args + FromArgMatches>(name: &'static str, flags: Vec<String>) -> PyResult<T> {
    let cmd = T::augment_args(Command::new(name).no_binary_name(true));
    let matches = cmd
        .try_get_matches_from(flags)
        .map_err(|e| PyValueError::new_err(usage_error(&e).to_string()))?;
    T::from_arg_matches(&matches).map_err(|e| PyValueError::new_err(usage_error(&e).to_string()))
}

/// Run `job` on a worker thread with the GIL released, checking for signals every 50 ms and
/// calling `progress(name, seconds)` about once a second. On an exception (Ctrl-C, or one raised
/// by the callback) the call returns at once; the worker is left to finish in the background.
fn interruptible<T: Send + 'static>(
    py: Python<'_>,
    name: &str,
    progress: Option<PyObject>,
    job: impl FnOnce() -> anyhow::Result<T> + Send + 'static,
) -> PyResult<T> {
    let (tx, rx) = channel();
    std::thread::Builder::new()
        .name(format!("crossdem {name}"))
        .spawn(move || {
            let _ = tx.send(job());
        })
        .map_err(|e| CrossdemError::new_err(format!("cannot start a worker thread: {e}")))?;
    let rx = std::sync::Mutex::new(rx); // shared with the GIL-free closure below
    let start = Instant::now();
    let mut next_report = 1.0;
    loop {
        match py.allow_threads(|| {
            let rx = rx.lock().unwrap_or_else(|e| e.into_inner());
            rx.recv_timeout(Duration::from_millis(50))
        }) {
            Ok(result) => return result.map_err(py_error),
            Err(RecvTimeoutError::Disconnected) => {
                return Err(CrossdemError::new_err(format!(
                    "{name}: the computation panicked (see the message above)"
                )))
            }
            Err(RecvTimeoutError::Timeout) => {
                py.check_signals()?;
                let t = start.elapsed().as_secs_f64();
                if let Some(cb) = progress.as_ref().filter(|_| t >= next_report) {
                    cb.call1(py, (name, t))?;
                    next_report = t.floor() + 1.0;
                }
            }
        }
    }
}

/// Read a packing file (every format the command line reads) as plain columns.
fn read_packing(path: PathBuf) -> PyResult<Columns> {
    let p = crossdem::io::read_any(&path, &crossdem::io::ReadOptions::default())
        .map_err(|e| py_error(e.into()))?;
    let pos = p.pos.iter().map(|v| [v.x, v.y, v.z]).collect();
    let meta = serde_json::Value::Object(p.meta.clone()).to_string();
    Ok((p.ids, pos, p.radius, p.cell.vectors(), meta))
}

/// Write a packing (the CSV + JSON format) after checking it as the reader checks a file: it is
/// written to a scratch folder and read back first, so nothing is written where it is refused.
fn write_packing(columns: Columns, path: PathBuf) -> PyResult<()> {
    let (ids, pos, radius, h, meta) = columns;
    let bad = |m: String| PyValueError::new_err(format!("{}: {m}", path.display()));
    let refused =
        |e: InputError, scratch: &Path| PyValueError::new_err(as_read_at(&e, scratch, &path));
    let cell = Cell::from_vectors(h).map_err(|e| bad(format!("cell: {e}")))?;
    let meta = match serde_json::from_str(&meta) {
        Ok(serde_json::Value::Object(m)) => m,
        _ => return Err(bad("meta: not a JSON object".into())),
    };
    let p = Packing {
        ids,
        pos: pos.into_iter().map(Into::into).collect(),
        radius,
        cell,
        meta,
    };
    let scratch = scratch_dir()?;
    let check = scratch.join(path.file_name().unwrap_or("packing.csv".as_ref()));
    let written = p
        .write(&check)
        .map_err(|e| CrossdemError::new_err(format!("{}: {e}", scratch.display())))
        .and_then(|_| Packing::read(&check).map_err(|e| refused(e, &scratch)));
    let _ = std::fs::remove_dir_all(&scratch);
    written?;
    p.write(&path)
        .map_err(|e| CrossdemError::new_err(format!("{}: cannot write: {e}", path.display())))
}

/// A fresh scratch folder in the system's temporary folder.
fn scratch_dir() -> PyResult<PathBuf> {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("crossdem-py-{}-{k}", std::process::id()));
    std::fs::create_dir_all(&d)
        .map_err(|e| CrossdemError::new_err(format!("{}: {e}", d.display())))?;
    Ok(d)
}

/// The reader's message about the scratch copy as a message about `path` (the copy has its
/// file name, so only the folder differs): as if the file at `path` had been read.
fn as_read_at(e: &InputError, scratch: &Path, path: &Path) -> String {
    let dir = path.parent().unwrap_or(Path::new(""));
    e.to_string().replace(
        &format!("{}/", scratch.display()),
        &if dir.as_os_str().is_empty() {
            String::new()
        } else {
            format!("{}/", dir.display())
        },
    )
}

/// `crossdem moduli FLAGS`: the result JSON (as text) and the reasons it is a failure.
fn moduli(
    py: Python<'_>,
    flags: Vec<String>,
    progress: Option<PyObject>,
) -> PyResult<(String, Vec<String>)> {
    let a: moduli_cmd::ModuliArgs = parse("moduli", flags)?;
    interruptible(py, "moduli", progress, move || {
        moduli_cmd::compute(&a, crossdem::progress::silent())
    })
}

/// `crossdem prepare FLAGS`: the path of the packing written.
fn prepare(py: Python<'_>, flags: Vec<String>, progress: Option<PyObject>) -> PyResult<PathBuf> {
    let a: prepare_cmd::PrepareArgs = parse("prepare", flags)?;
    interruptible(py, "prepare", progress, move || {
        Ok(prepare_cmd::prepared(&a, crossdem::progress::silent())?.path)
    })
}

/// `crossdem validate FLAGS` (its one entry point, reports in `--out`): the command's exit code
/// (0, or 1 when a check failed) and its message; the caller reads `--out`/report.json.
fn validate(
    py: Python<'_>,
    flags: Vec<String>,
    progress: Option<PyObject>,
) -> PyResult<(i32, String)> {
    let a: validate_cmd::ValidateArgs = parse("validate", flags)?;
    interruptible(
        py,
        "validate",
        progress,
        move || match validate_cmd::validate(a) {
            Ok(()) => Ok((0, String::new())),
            Err(e) => match e.downcast_ref::<CliFailed>() {
                Some(f) if f.code == 1 => Ok((1, f.message.clone())),
                _ => Err(e),
            },
        },
    )
}

type PyArgs<'a, 'py> = &'a Bound<'py, PyTuple>;

/// The arguments of a function of the module as one Rust value (positional only).
fn arg<'py, T: FromPyObject<'py>>(args: PyArgs<'_, 'py>, k: usize) -> PyResult<T> {
    args.get_item(k)?.extract()
}

/// The optional progress callback, the second positional argument (None: silent).
fn callback(args: PyArgs<'_, '_>) -> PyResult<Option<PyObject>> {
    if args.len() < 2 {
        return Ok(None);
    }
    let cb = args.get_item(1)?;
    Ok((!cb.is_none()).then(|| cb.unbind()))
}

/// A function of the module from a closure over its positional arguments.
fn add<F, T>(m: &Bound<'_, PyModule>, name: &'static CStr, doc: &'static CStr, f: F) -> PyResult<()>
where
    F: Fn(PyArgs<'_, '_>) -> PyResult<T> + Send + 'static,
    T: for<'py> IntoPyObject<'py>,
{
    let fun = PyCFunction::new_closure(m.py(), Some(name), Some(doc), move |args, _kwargs| {
        f(args).and_then(|v| v.into_py_any(args.py()))
    })?;
    m.add(name.to_str().expect("ASCII names"), fun)
}

/// The module `crossdem._native` (built without pyo3's macros, so that the wheel shares the
/// crossdem library that `cargo build --release` compiled: the macros' `syn` features would
/// rebuild every crate that derives).
fn module(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    // An extension module must come from a module definition (Python checks it on import).
    static mut DEF: ffi::PyModuleDef = ffi::PyModuleDef {
        m_base: ffi::PyModuleDef_HEAD_INIT,
        m_name: c"crossdem._native".as_ptr(),
        m_doc: c"The Rust half of the crossdem package.".as_ptr(),
        m_size: -1,
        m_methods: std::ptr::null_mut(),
        m_slots: std::ptr::null_mut(),
        m_traverse: None,
        m_clear: None,
        m_free: None,
    };
    // SAFETY: called with the GIL held, once per import; Python keeps the definition's address.
    let m = unsafe {
        Bound::from_owned_ptr_or_err(py, ffi::PyModule_Create(std::ptr::addr_of_mut!(DEF)))?
            .downcast_into::<PyModule>()?
    };
    add(&m, c"read_packing", c"read_packing(path) -> columns", |a| {
        read_packing(arg(a, 0)?)
    })?;
    add(&m, c"write_packing", c"write_packing(columns, path)", |a| {
        write_packing(arg(a, 0)?, arg(a, 1)?)
    })?;
    add(
        &m,
        c"moduli",
        c"moduli(flags, progress) -> (json, why)",
        |a| moduli(a.py(), arg(a, 0)?, callback(a)?),
    )?;
    add(&m, c"prepare", c"prepare(flags, progress) -> path", |a| {
        prepare(a.py(), arg(a, 0)?, callback(a)?)
    })?;
    add(
        &m,
        c"validate",
        c"validate(flags, progress) -> (exit, message)",
        |a| validate(a.py(), arg(a, 0)?, callback(a)?),
    )?;
    m.add("CrossdemError", py.get_type::<CrossdemError>())?;
    m.add("Failed", py.get_type::<Failed>())?;
    Ok(m)
}

/// The module's entry point, called by Python's import with the GIL held.
///
/// # Safety
/// Called only by the Python interpreter, once per import.
#[no_mangle]
pub unsafe extern "C" fn PyInit__native() -> *mut ffi::PyObject {
    Python::with_gil(|py| match module(py) {
        Ok(m) => m.into_ptr(),
        Err(e) => {
            e.restore(py);
            std::ptr::null_mut()
        }
    })
}
