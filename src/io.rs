//! Files: atomic writes, so that a killed job never leaves a half-written artifact under its
//! final name.

use std::io::Write;
use std::path::Path;

use crate::{Error, Result};

/// Writes `bytes` to `path` atomically: to a temporary file beside it, synced, then renamed.
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
    let path = path.as_ref();
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let Some(name) = path.file_name() else {
        return Err(Error::invalid(format!("output path {}", path.display()), "has no file name"));
    };
    let mut tmp_name = name.to_os_string();
    tmp_name.push(format!(".tmp{}", std::process::id()));
    let tmp = dir.join(tmp_name);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// Writes a table as Parquet (uncompressed: the build carries no codec) atomically.
pub fn write_parquet(path: impl AsRef<Path>, df: &mut polars::prelude::DataFrame) -> Result<()> {
    use polars::prelude::{ParquetCompression, ParquetWriter};
    let path = path.as_ref();
    let mut bytes = Vec::new();
    ParquetWriter::new(&mut bytes)
        .with_compression(ParquetCompression::Uncompressed)
        .finish(df)
        .map_err(|e| Error::invalid(format!("table for {}", path.display()), e.to_string()))?;
    write_atomic(path, &bytes)
}

/// Reads a Parquet table.
pub fn read_parquet(path: impl AsRef<Path>) -> Result<polars::prelude::DataFrame> {
    use polars::prelude::{ParquetReader, SerReader};
    let path = path.as_ref();
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    ParquetReader::new(file)
        .finish()
        .map_err(|e| Error::invalid(format!("Parquet file {}", path.display()), e.to_string()))
}

/// SHA-256 of a file's bytes, as lower-case hex.
pub fn file_sha256(path: impl AsRef<Path>) -> Result<String> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(sha256_hex(&bytes))
}

/// Checks that the file at `path` hashes to `expected`, the SHA-256 that the manifest field
/// `field` records; an error naming `what` otherwise (a file edited or half-written after its
/// manifest). Returns the hash.
pub fn verify_file_sha256(path: impl AsRef<Path>, expected: &str, what: &str, field: &str) -> Result<String> {
    let path = path.as_ref();
    let actual = file_sha256(path)?;
    if actual != expected {
        return Err(Error::invalid(
            format!("{what} {}", path.display()),
            format!("does not match its manifest's {field} (edited or half-written)"),
        ));
    }
    Ok(actual)
}

/// SHA-256 of bytes, as lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Writes `value` as pretty JSON atomically.
pub fn write_json<T: serde::Serialize>(path: impl AsRef<Path>, value: &T) -> Result<()> {
    let path = path.as_ref();
    let json = serde_json::to_vec_pretty(value)
        .map_err(|e| Error::invalid(format!("JSON for {}", path.display()), e.to_string()))?;
    write_atomic(path, &json)
}

/// Reads a JSON file into `T`.
pub fn read_json<T: serde::de::DeserializeOwned>(path: impl AsRef<Path>) -> Result<T> {
    let path = path.as_ref();
    let text = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_slice(&text)
        .map_err(|e| Error::invalid(format!("JSON file {}", path.display()), e.to_string()))
}

/// The CPU's model name (Linux: from /proc/cpuinfo), for the record of where a number was
/// measured: the machines here change between sessions, and figures compare only on one.
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

/// Memory the system can give a new job (Linux: `MemAvailable` of /proc/meminfo), in bytes;
/// `None` where it cannot be read.
pub fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

fn gib(bytes: f64) -> String {
    format!("{:.1} GiB", bytes / (1u64 << 30) as f64)
}

/// Refuses up front a job whose memory, `bytes` by its own estimate, is more than the machine
/// has available; `what` names the input that sizes it. Passes where the memory is unknown.
pub fn check_memory(what: &str, bytes: f64) -> Result<()> {
    match available_memory() {
        Some(free) if bytes > free => Err(Error::invalid(
            what.to_string(),
            format!("needs about {} of memory, and {} is available", gib(bytes), gib(free)),
        )),
        _ => Ok(()),
    }
}

/// Refuses up front a job that would write more than the free space of the file system
/// holding `dir` (or the nearest folder above it that exists): `bytes` by its own estimate.
pub fn check_disk(dir: &Path, what: &str, bytes: f64) -> Result<()> {
    let mut probe = dir;
    while !probe.exists() {
        match probe.parent() {
            Some(p) if !p.as_os_str().is_empty() => probe = p,
            _ => {
                probe = Path::new(".");
                break;
            }
        }
    }
    match fs4::available_space(probe) {
        Ok(free) if bytes > free as f64 => Err(Error::invalid(
            what.to_string(),
            format!(
                "would write about {} to {}, which has {} free",
                gib(bytes),
                dir.display(),
                gib(free as f64)
            ),
        )),
        _ => Ok(()),
    }
}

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
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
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
                return Err(Error::invalid(
                    format!("folder {}", dir.display()),
                    "is being written by another process (its .lock is held); wait for it, or choose another folder",
                ));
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
        let e = FolderLock::acquire(&dir).unwrap_err().to_string();
        assert!(e.contains("another process") && e.contains(&dir.display().to_string()), "{e}");
        drop(first);
        FolderLock::acquire(&dir).unwrap();
        assert!(
            is_temporary("model.safetensors.new123") && !is_temporary("a.tmpx1") && !is_temporary("b.new")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
