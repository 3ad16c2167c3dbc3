//! Folder locks: one writer per artifact folder, and the temporaries of killed jobs swept.

use std::path::Path;

use crate::{Error, Result};

/// An exclusive hold on a folder that a long job writes (its `.lock` file, locked with the
/// operating system's advisory lock): a second job on the same folder is refused at once, not
/// left to interleave its files with the first's. Released when dropped (or when the process
/// dies, however it dies).
#[derive(Debug)]
pub struct FolderLock {
    _file: std::fs::File,
}

impl FolderLock {
    /// Creates `dir` if needed and takes its lock; an error naming it if another process holds
    /// it. With the lock held no other writer is alive there, so the temporary files a killed job
    /// left (`NAME.tmpPID`, `NAME.newPID`) are removed.
    pub fn acquire(dir: &Path) -> Result<Self> {
        super::create_folder(dir)?;
        let path = dir.join(".lock");
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(|e| Error::io(&path, e))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(Error::Locked { path: dir.to_path_buf() });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(Error::io(&path, e)),
        }
        remove_stale_temporaries(dir);
        Ok(FolderLock { _file: file })
    }
}

/// Whether `name` is one of the toolkit's temporary names: `X.tmpPID` or `X.newPID`.
fn is_temporary(name: &str) -> bool {
    [".tmp", ".new"].iter().any(|tag| {
        name.rfind(tag).is_some_and(|i| {
            let digits = &name[i + tag.len()..];
            !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())
        })
    })
}

fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        if entry.file_name().to_str().is_some_and(is_temporary) && entry.path().is_file() {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_locked_folder_refuses_a_second_writer_and_its_stale_temporaries_go() {
        let dir = std::env::temp_dir().join(format!("ngdf-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("queries_000.parquet.tmp29707"), b"torn").unwrap();
        std::fs::write(dir.join("keep.tmp"), b"not ours").unwrap();
        let first = FolderLock::acquire(&dir).unwrap();
        assert!(!dir.join("queries_000.parquet.tmp29707").exists() && dir.join("keep.tmp").exists());
        let e = FolderLock::acquire(&dir).unwrap_err();
        // A caller can tell a held lock from a bad input, and wait.
        assert!(matches!(&e, Error::Locked { path } if *path == dir), "{e:?}");
        let e = e.to_string();
        assert!(e.contains("another process") && e.contains(&dir.display().to_string()), "{e}");
        drop(first);
        FolderLock::acquire(&dir).unwrap();
        assert!(
            is_temporary("model.safetensors.new123") && !is_temporary("a.tmpx1") && !is_temporary("b.new")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
