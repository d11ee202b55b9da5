//! File output that never leaves a half-written file behind.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::StageError;

/// Writes `bytes` to `path` atomically: into a temporary file in the same directory, flushed
/// to disk, then renamed over `path`. On any failure the previous file at `path` (if any) is
/// left untouched and the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StageError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| StageError::Write {
            path: path.to_path_buf(),
            what: "is not a file path",
            source: std::io::Error::from(std::io::ErrorKind::InvalidInput),
        })?
        .to_string_lossy()
        .into_owned();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let fail = |what: &'static str, p: &Path| {
        let p = p.to_path_buf();
        move |source| StageError::Write {
            path: p,
            what,
            source,
        }
    };
    let result = (|| -> Result<(), StageError> {
        let mut f = std::fs::File::create(&tmp).map_err(fail("cannot create", &tmp))?;
        f.write_all(bytes).map_err(fail("cannot write", &tmp))?;
        f.sync_all().map_err(fail("cannot flush", &tmp))?;
        std::fs::rename(&tmp, path).map_err(fail("cannot rename the temporary file to", path))?;
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_replaces() {
        let dir = std::env::temp_dir().join(format!("mannequin-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.bin");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let bad = dir.join("missing-dir").join("b.bin");
        let e = write_atomic(&bad, b"x").unwrap_err().to_string();
        assert!(e.contains("cannot create"), "{e}");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
