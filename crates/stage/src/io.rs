//! File output that never leaves a half-written file behind, even when the process is killed.
//!
//! A file is written into a temporary file beside it, named `.{name}.tmp-{pid}`, flushed to
//! disk and renamed over the target: a rename is atomic, so the target is the old file or the
//! new one, never a part. A process killed before its rename leaves its temporary file; the
//! next write of the same target removes the temporary files of processes that no longer run
//! ([`write_atomic`]). Two files that belong together (a `.gltf` and its buffer) are made one
//! by naming the second after its content ([`crate::export::gltf::write_gltf`]).

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::StageError;

fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

fn file_name(path: &Path) -> Result<String, StageError> {
    Ok(path
        .file_name()
        .ok_or_else(|| StageError::Write {
            path: path.to_path_buf(),
            what: "is not a file path",
            error: std::io::Error::from(std::io::ErrorKind::InvalidInput),
        })?
        .to_string_lossy()
        .into_owned())
}

/// Whether process `pid` still runs: on Linux, whether `/proc/{pid}` exists; elsewhere
/// unknown (`None`).
fn process_runs(pid: u32) -> Option<bool> {
    let proc = Path::new("/proc");
    proc.is_dir().then(|| proc.join(pid.to_string()).exists())
}

/// Removes the temporary files of `name` in `dir` that processes which no longer run left
/// behind (killed between writing and renaming). Where it cannot tell whether a process runs,
/// it removes those older than an hour.
pub fn remove_stale_temps(dir: &Path, name: &str) {
    remove_stale_temps_of(dir, |n| n == name);
}

/// [`remove_stale_temps`] for every target name `is_target` accepts.
pub fn remove_stale_temps_of(dir: &Path, is_target: impl Fn(&str) -> bool) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let me = std::process::id();
    for e in entries.flatten() {
        let file = e.file_name();
        let Some((target, rest)) = file
            .to_str()
            .and_then(|f| f.strip_prefix('.'))
            .and_then(|f| f.rsplit_once(".tmp-"))
        else {
            continue;
        };
        if !is_target(target) {
            continue;
        }
        let Ok(pid) = rest.parse::<u32>() else {
            continue;
        };
        if pid == me {
            continue;
        }
        let stale = match process_runs(pid) {
            Some(runs) => !runs,
            None => e
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age.as_secs() > 3600),
        };
        if stale {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Checks, before any long work, that `path` can be written: its folder exists and takes a
/// new file (a probe file is created and removed), and `path` is not a folder.
///
/// Errors: [`StageError::Write`] naming the path and the reason.
pub fn check_writable(path: &Path) -> Result<(), StageError> {
    let name = file_name(path)?;
    if path.is_dir() {
        return Err(StageError::Write {
            path: path.to_path_buf(),
            what: "is a folder, not a file:",
            error: std::io::Error::from(std::io::ErrorKind::IsADirectory),
        });
    }
    let probe = folder_of(path).join(format!(".{name}.tmp-{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(error) => Err(StageError::Write {
            path: path.to_path_buf(),
            what: "cannot write",
            error,
        }),
    }
}

/// Writes `bytes` to `path` atomically: into a temporary file in the same folder, flushed to
/// disk, then renamed over `path` (and the folder flushed). On any failure the previous file
/// at `path` (if any) is left untouched and the temporary file is removed; a kill leaves at
/// most the temporary file, which the next write of `path` removes.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StageError> {
    let dir = folder_of(path);
    let name = file_name(path)?;
    remove_stale_temps(&dir, &name);
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let fail = |what: &'static str, p: &Path| {
        let p = p.to_path_buf();
        move |error| StageError::Write {
            path: p,
            what,
            error,
        }
    };
    let result = (|| -> Result<(), StageError> {
        let mut f = std::fs::File::create(&tmp).map_err(fail("cannot create", &tmp))?;
        f.write_all(bytes).map_err(fail("cannot write", &tmp))?;
        f.sync_all().map_err(fail("cannot flush", &tmp))?;
        std::fs::rename(&tmp, path).map_err(fail("cannot rename the temporary file to", path))?;
        // The rename itself reaches the disk with the folder (best effort: not every system
        // opens folders).
        if let Ok(d) = std::fs::File::open(&dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// A 64-bit FNV-1a hash of `bytes` as 16 hexadecimal digits: a content name for files that
/// must not overwrite each other.
pub fn content_hash(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("mannequin-io-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn writes_and_replaces() {
        let dir = temp_dir("replace");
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

    #[test]
    fn a_dead_process_temporary_file_is_removed_by_the_next_write() {
        let dir = temp_dir("stale");
        // No process has this id (above the kernel's pid limit of 2^22).
        let stale = dir.join(".a.glb.tmp-4194399");
        let other = dir.join(".b.glb.tmp-4194399");
        std::fs::write(&stale, b"half").unwrap();
        std::fs::write(&other, b"half").unwrap();
        write_atomic(&dir.join("a.glb"), b"whole").unwrap();
        assert!(
            !stale.exists(),
            "the dead process's temporary file of a.glb is gone"
        );
        assert!(other.exists(), "another file's temporary file stays");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn writability_is_checked_before_the_work() {
        let dir = temp_dir("check");
        assert!(check_writable(&dir.join("out.glb")).is_ok());
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            0,
            "the probe is removed"
        );
        let e = check_writable(&dir.join("no/such/out.glb"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no/such/out.glb"), "{e}");
        assert!(check_writable(&dir).is_err(), "a folder is not a file");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn content_hashes_differ_with_the_content() {
        assert_eq!(content_hash(b""), "cbf29ce484222325");
        assert_ne!(content_hash(b"a"), content_hash(b"b"));
        assert_eq!(content_hash(b"abc").len(), 16);
    }
}
