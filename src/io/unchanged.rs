//! A file read more than once in one run, held to be the file read the first time: the digest of
//! its bytes is taken then and checked at every later read, so a file rewritten in between (by
//! the user, or another run) is refused instead of mixing two packings in one result.

use super::InputError;
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};

/// The digest of a file's bytes (SipHash with fixed keys: the same for the same bytes within a
/// run).
fn digest(path: &Path) -> Result<u64, InputError> {
    let bytes =
        std::fs::read(path).map_err(|e| InputError::file(path, format!("cannot read: {e}")))?;
    let mut h = std::collections::hash_map::DefaultHasher::new();
    bytes.hash(&mut h);
    Ok(h.finish())
}

/// A file as it was when first read.
#[derive(Debug, Clone)]
pub struct Unchanged {
    path: PathBuf,
    digest: u64,
}

impl Unchanged {
    /// `path` as it is now.
    pub fn new(path: &Path) -> Result<Self, InputError> {
        Ok(Unchanged {
            path: path.to_path_buf(),
            digest: digest(path)?,
        })
    }

    /// The file read again by `read`; an error naming it where its bytes changed since
    /// [`Unchanged::new`].
    pub fn read<T>(&self, read: impl FnOnce(&Path) -> anyhow::Result<T>) -> anyhow::Result<T> {
        if digest(&self.path)? != self.digest {
            return Err(InputError::file(
                &self.path,
                "changed while this run was reading it (each stage reads it again): rerun once \
                 nothing writes it",
            )
            .into());
        }
        read(&self.path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_reads_again_while_unchanged_and_is_refused_once_rewritten() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.csv");
        std::fs::write(&path, "id,x,y,z,r\n1,0,0,0,1e-4\n").unwrap();
        let file = Unchanged::new(&path).unwrap();
        let text = |p: &Path| Ok(std::fs::read_to_string(p)?);
        assert_eq!(file.read(text).unwrap().lines().count(), 2);
        // the same length, one digit changed
        std::fs::write(&path, "id,x,y,z,r\n1,0,0,0,2e-4\n").unwrap();
        let e = file.read(text).unwrap_err();
        let input = e
            .downcast_ref::<InputError>()
            .expect("an input error (exit 2)");
        assert_eq!(input.file, path);
        assert!(input.message.contains("changed"), "{}", input.message);
    }
}
