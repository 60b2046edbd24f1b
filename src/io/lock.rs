//! The output-folder lock: one crossdem process at a time writes a folder (`prepare`, `paper`,
//! `validate`, `bench`). The lock is an advisory `flock(2)` on `DIR/.crossdem.lock`, held while
//! the [`FolderLock`] lives; the kernel drops it when the process ends, however it ends, so a
//! killed run never leaves the folder stuck. The file keeps the holder's pid, host and command for
//! the message of the one refused. The file itself stays (removing it would let a third process
//! lock a new file while a second still holds the old one).

use super::InputError;
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// The lock file's name inside the folder.
pub const LOCK_FILE: &str = ".crossdem.lock";

/// A held lock on an output folder; dropping it releases the folder.
#[derive(Debug)]
pub struct FolderLock {
    _file: File,
    /// The lock file.
    pub path: PathBuf,
}

/// This process as the lock file records it: `pid PID on HOST: crossdem ARGS`.
fn holder() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "unknown host".into());
    let args: Vec<String> = std::env::args().skip(1).collect();
    format!(
        "pid {} on {host}: crossdem {}",
        std::process::id(),
        args.join(" ")
    )
}

/// Create `dir` if needed and lock it for this process; refused at once (exit 2, an
/// [`InputError`] naming the folder and the holder) when another process holds it.
pub fn lock_folder(dir: &Path) -> Result<FolderLock, InputError> {
    let io_error = |what: &str, e: std::io::Error| {
        InputError::field(
            dir,
            "--out",
            format!("cannot {what}: {e} (give another --out)"),
        )
    };
    std::fs::create_dir_all(dir).map_err(|e| io_error("create the output folder", e))?;
    let path = dir.join(LOCK_FILE);
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|e| io_error("open the lock file", e))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            let mut who = String::new();
            let _ = file.read_to_string(&mut who);
            let who = who.trim();
            let who = if who.is_empty() {
                "another crossdem process"
            } else {
                who
            };
            return Err(InputError::field(
                dir,
                "--out",
                format!(
                    "the output folder is in use by {who} ({}); wait for it to finish or give \
                     another --out",
                    path.display()
                ),
            ));
        }
        Err(TryLockError::Error(e)) => return Err(io_error("lock the output folder", e)),
    }
    let record = (|| {
        file.set_len(0)?;
        file.seek(SeekFrom::Start(0))?;
        writeln!(file, "{}", holder())?;
        file.flush()
    })();
    record.map_err(|e| io_error("write the lock file", e))?;
    Ok(FolderLock { _file: file, path })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_is_refused_until_the_first_is_dropped() {
        let d = tempfile::tempdir().unwrap();
        let first = lock_folder(d.path()).unwrap();
        let e = lock_folder(d.path()).unwrap_err().to_string();
        assert!(e.contains("in use by pid"), "{e}");
        assert!(e.contains(&format!("pid {} on", std::process::id())), "{e}");
        drop(first);
        lock_folder(d.path()).unwrap();
    }
}
