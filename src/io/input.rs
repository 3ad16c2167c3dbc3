//! The one gate every file the toolkit reads goes through: it must be a regular file (a FIFO, a
//! device or a folder is refused at once, before any read), within a size cap that names itself,
//! and it is read through a bounded reader (a file that grows past its cap while read is refused
//! too). Each kind of input has its cap here, so a limit is found in one place.

use std::io::Read as _;
use std::path::Path;

use crate::{Error, Result};

const MIB: u64 = 1 << 20;

/// What is read, and the most bytes it may have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// A TOML or JSON config, plan, receipt or manifest.
    Config,
    /// A mesh file (OBJ, STL): 2M triangles of binary STL are 100 MB.
    Mesh,
    /// A grasp file (CSV, JSON, NPY).
    Grasps,
    /// A table (Parquet) or a tensor file.
    Table,
    /// A log or other text the toolkit wrote and reads back.
    Text,
}

impl InputKind {
    /// The cap (bytes).
    pub fn max_bytes(self) -> u64 {
        match self {
            InputKind::Config => 16 * MIB,
            InputKind::Mesh => 1024 * MIB,
            InputKind::Grasps => 512 * MIB,
            InputKind::Table => 8192 * MIB,
            InputKind::Text => 64 * MIB,
        }
    }

    fn name(self) -> &'static str {
        match self {
            InputKind::Config => "a config",
            InputKind::Mesh => "a mesh file",
            InputKind::Grasps => "a grasp file",
            InputKind::Table => "a table",
            InputKind::Text => "a text file",
        }
    }
}

/// What a path's metadata says it is: "a regular file", "a directory", "a FIFO", ...
pub fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let ft = meta.file_type();
    if ft.is_file() {
        "a regular file"
    } else if ft.is_dir() {
        "a directory"
    } else if ft.is_fifo() {
        "a FIFO"
    } else if ft.is_char_device() {
        "a character device"
    } else if ft.is_block_device() {
        "a block device"
    } else if ft.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Checks `path` is a regular file within `kind`'s cap and returns its length; the error names
/// the file and the fault.
pub fn check_input(path: &Path, kind: InputKind) -> Result<u64> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if !meta.file_type().is_file() {
        let what = kind_of(&meta);
        return Err(Error::invalid(
            format!("input {}", path.display()),
            format!("is {what}, not a regular file ({} expected)", kind.name()),
        ));
    }
    let cap = kind.max_bytes();
    if meta.len() > cap {
        return Err(Error::invalid(
            format!("input {}", path.display()),
            format!(
                "is {:.1} MiB, more than the {} MiB cap for {}",
                meta.len() as f64 / MIB as f64,
                cap / MIB,
                kind.name()
            ),
        ));
    }
    Ok(meta.len())
}

/// Opens `path` after [`check_input`], for a reader that streams it; the reader stops at the cap.
pub fn open_input(path: &Path, kind: InputKind) -> Result<std::io::Take<std::fs::File>> {
    check_input(path, kind)?;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    Ok(file.take(kind.max_bytes()))
}

/// Reads `path` whole after [`check_input`], through a reader bounded by the cap.
pub fn read_input(path: &Path, kind: InputKind) -> Result<Vec<u8>> {
    let len = check_input(path, kind)?;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(kind.max_bytes() + 1).read_to_end(&mut bytes).map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > kind.max_bytes() {
        return Err(Error::invalid(
            format!("input {}", path.display()),
            format!("grew past the {} MiB cap for {} while it was read", kind.max_bytes() / MIB, kind.name()),
        ));
    }
    Ok(bytes)
}

/// [`read_input`] of a file that may not exist yet (a state to resume, a journal): `None` only
/// when nothing is at `path`; anything else there goes through the gate.
pub fn read_input_if_present(path: &Path, kind: InputKind) -> Result<Option<Vec<u8>>> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        _ => read_input(path, kind).map(Some),
    }
}

/// [`read_input`] as UTF-8 text.
pub fn read_input_text(path: &Path, kind: InputKind) -> Result<String> {
    utf8(path, read_input(path, kind)?)
}

/// `bytes` read from `path` as UTF-8 text.
pub fn utf8(path: &Path, bytes: Vec<u8>) -> Result<String> {
    String::from_utf8(bytes).map_err(|e| {
        Error::invalid(
            format!("input {}", path.display()),
            format!("is not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fifo_a_device_and_a_folder_are_refused_before_any_read_and_a_file_is_read() {
        let dir = std::env::temp_dir().join(format!("ngdf-input-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("pipe.stl");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        // Opening a FIFO for reading would block until a writer comes: the gate must not open it.
        let e = read_input(&fifo, InputKind::Mesh).unwrap_err().to_string();
        assert!(e.contains("pipe.stl") && e.contains("a FIFO"), "{e}");
        let e = read_input(Path::new("/dev/zero"), InputKind::Mesh).unwrap_err().to_string();
        assert!(e.contains("/dev/zero") && e.contains("character device"), "{e}");
        let e = read_input_text(&dir, InputKind::Config).unwrap_err().to_string();
        assert!(e.contains("a directory"), "{e}");
        let file = dir.join("c.toml");
        std::fs::write(&file, "a = 1\n").unwrap();
        assert_eq!(read_input_text(&file, InputKind::Config).unwrap(), "a = 1\n");
        // A symlink to a device is the device.
        let link = dir.join("z.stl");
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        assert!(read_input(&link, InputKind::Mesh).unwrap_err().to_string().contains("character device"));
        std::fs::write(dir.join("bad.toml"), [0xffu8, 0xfe]).unwrap();
        assert!(
            read_input_text(&dir.join("bad.toml"), InputKind::Config)
                .unwrap_err()
                .to_string()
                .contains("UTF-8")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_file_over_its_cap_is_refused_with_its_size_and_the_cap() {
        let dir = std::env::temp_dir().join(format!("ngdf-input-cap-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let big = dir.join("big.toml");
        // A sparse file: its length, not its blocks.
        let f = std::fs::File::create(&big).unwrap();
        f.set_len(InputKind::Config.max_bytes() + 1).unwrap();
        let e = read_input_text(&big, InputKind::Config).unwrap_err().to_string();
        assert!(e.contains("big.toml") && e.contains("16 MiB cap for a config"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
