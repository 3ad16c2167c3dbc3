//! Files: atomic writes, so that a killed job never leaves a half-written artifact under its
//! final name; the artifact convention every stage's output folder follows ([`artifact`]); the
//! one Parquet codec for tables of poses ([`table`]); folder locks ([`lock`]); the machine's
//! memory, disk and CPU as the size checks and the records of measurements see them.

pub mod artifact;
pub mod input;
pub mod journal;
pub mod lock;
pub mod table;

pub use artifact::{Artifact, Listed, Manifest};
pub use lock::FolderLock;

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::{Error, Result};

/// Makes folder `dir` (and its parents) if it is not there; a path that is a file (or another
/// non-folder) is refused naming it, instead of the system's bare "File exists".
pub fn create_folder(dir: impl AsRef<Path>) -> Result<()> {
    let dir = dir.as_ref();
    if let Some(kind) = dir.metadata().ok().filter(|m| !m.is_dir()).map(|m| input::kind_of(&m)) {
        return Err(Error::invalid(
            format!("folder {}", dir.display()),
            format!("is {kind}, not a folder: give the path of a folder (an existing one, or a new one)"),
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))
}

/// Writes `bytes` to `path` atomically: to a temporary file beside it, synced, then renamed.
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
    let path = path.as_ref();
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    create_folder(dir)?;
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

/// A table as Parquet bytes (uncompressed: the build carries no codec); `what` names it in
/// errors.
pub fn parquet_bytes(df: &mut polars::prelude::DataFrame, what: &str) -> Result<Vec<u8>> {
    use polars::prelude::{ParquetCompression, ParquetWriter};
    let mut bytes = Vec::new();
    ParquetWriter::new(&mut bytes)
        .with_compression(ParquetCompression::Uncompressed)
        .finish(df)
        .map_err(Error::table(format!("table {what}")))?;
    Ok(bytes)
}

/// Writes a table as Parquet atomically.
pub fn write_parquet(path: impl AsRef<Path>, df: &mut polars::prelude::DataFrame) -> Result<()> {
    let path = path.as_ref();
    let bytes = parquet_bytes(df, &format!("for {}", path.display()))?;
    write_atomic(path, &bytes)
}

/// Reads a Parquet table.
pub fn read_parquet(path: impl AsRef<Path>) -> Result<polars::prelude::DataFrame> {
    use polars::prelude::{ParquetReader, SerReader};
    let path = path.as_ref();
    input::check_input(path, input::InputKind::Table)?;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    ParquetReader::new(file).finish().map_err(Error::table(format!("Parquet file {}", path.display())))
}

/// SHA-256 of a file's bytes, as lower-case hex, streamed (a regular file within the largest
/// input cap: [`input::InputKind::Table`]'s).
pub fn file_sha256(path: impl AsRef<Path>) -> Result<String> {
    use sha2::{Digest, Sha256};
    let path = path.as_ref();
    let mut reader = input::open_input(path, input::InputKind::Table)?;
    let mut hasher = Sha256::new();
    std::io::copy(&mut reader, &mut hasher).map_err(|e| Error::io(path, e))?;
    Ok(lower_hex(&hasher.finalize()))
}

/// SHA-256 of bytes, as lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    lower_hex(&Sha256::digest(bytes))
}

fn lower_hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// For serde's `skip_serializing_if`: a setting at its zero, left out of its artifact's JSON so
/// that configs and cache keys from before the setting existed stay as they were.
pub(crate) fn is_zero<T: Default + PartialEq>(x: &T) -> bool {
    *x == T::default()
}

/// Writes `value` as pretty JSON atomically.
pub fn write_json<T: serde::Serialize>(path: impl AsRef<Path>, value: &T) -> Result<()> {
    let path = path.as_ref();
    let json =
        serde_json::to_vec_pretty(value).map_err(Error::json(format!("JSON for {}", path.display())))?;
    write_atomic(path, &json)
}

/// Reads a config (TOML, JSON, URDF) through the input gate ([`input::InputKind::Config`]).
pub fn read_config_text(path: impl AsRef<Path>) -> Result<String> {
    input::read_input_text(path.as_ref(), input::InputKind::Config)
}

/// Checks up front that a file can be written at `path` (its folder exists, or can be made, and
/// takes a file; `path` is not a folder), so that a long job does not find out at its end.
pub fn check_writable(path: &Path) -> Result<()> {
    if path.is_dir() {
        return Err(Error::invalid(format!("output {}", path.display()), "is a directory, not a file"));
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    create_folder(parent)?;
    let probe = parent.join(format!(".ngdf-write-check.tmp{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| {
        Error::invalid(format!("output {}", path.display()), format!("its folder cannot be written: {e}"))
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Refuses to write `what` over a file already at `path` unless `ours` says that file is an
/// earlier output of the same kind (a recording, a plan's record): a mistyped output path must not
/// replace somebody's mesh or config. No file there, or an earlier output, is `Ok`.
pub fn check_replaceable(path: &Path, what: &str, ours: &dyn Fn(&Path) -> bool) -> Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.is_file() && !ours(path) => Err(Error::invalid(
            format!("output {}", path.display()),
            format!("is a file that is not {what}: it would be replaced; remove it or give another path"),
        )),
        _ => Ok(()),
    }
}

/// Whether the file at `path` starts with `magic`.
pub fn starts_with(path: &Path, magic: &[u8]) -> bool {
    use std::io::Read;
    let mut head = vec![0u8; magic.len()];
    std::fs::File::open(path).and_then(|mut f| f.read_exact(&mut head)).is_ok() && head == magic
}

/// Parses TOML `text` into `T`; `what` names it ("config PATH"). The error ([`Error::Config`]) gives the
/// line, the column, the parser's message and the offending line cut to 80 characters, however
/// long the value was.
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, what: &str) -> Result<T> {
    toml::from_str(text).map_err(|e| {
        let detail = match e.span() {
            Some(span) => {
                let at = span.start.min(text.len());
                let before = &text[..text.floor_char_boundary(at)];
                let line = before.matches('\n').count() + 1;
                let line_start = before.rfind('\n').map_or(0, |i| i + 1);
                let column = before[line_start..].chars().count() + 1;
                let shown = cut_to(text[line_start..].lines().next().unwrap_or(""), 80);
                format!("line {line}, column {column}: {} (`{shown}`)", cut_to(e.message().trim(), 200))
            }
            None => cut_to(e.message().trim(), 200),
        };
        Error::Config { what: what.to_string(), detail }
    })
}

/// `text` cut to `n` characters, marked where it was cut (a parser's message can quote a whole value).
fn cut_to(text: &str, n: usize) -> String {
    if text.chars().count() <= n {
        return text.to_string();
    }
    format!("{} ...", text.chars().take(n).collect::<String>())
}

/// Reads a TOML config through the input gate and parses it ([`parse_toml`]), its `extends`
/// resolved ([`read_toml_text`]).
pub fn read_toml<T: serde::de::DeserializeOwned>(path: impl AsRef<Path>) -> Result<T> {
    let path = path.as_ref();
    parse_toml(&read_toml_text(path)?, &format!("config {}", path.display()))
}

/// How deep `extends` may chain (a config extending one that extends another ...).
pub const MAX_EXTENDS_DEPTH: usize = 8;

/// The text of a TOML config with its `extends = "base.toml"` resolved: the base (a path
/// relative to the config's folder, itself read this way) with this file's keys laid over it,
/// tables merged key by key, and `extends` dropped. A config without `extends` is returned as
/// its bytes are; one with it as the merged TOML, so that what a program records is the whole
/// config it ran. Errors name the file: a base that is missing or not TOML, an `extends` that
/// is not a string, a circle, or a chain deeper than [`MAX_EXTENDS_DEPTH`].
pub fn read_toml_text(path: impl AsRef<Path>) -> Result<String> {
    let path = path.as_ref();
    let text = read_config_text(path)?;
    let table: toml::Table = parse_toml(&text, &format!("config {}", path.display()))?;
    if !table.contains_key("extends") {
        return Ok(text);
    }
    let merged = resolve_extends(path, table, &mut Vec::new())?;
    let body = toml::to_string(&merged)
        .map_err(|e| Error::Config { what: format!("config {}", path.display()), detail: e.to_string() })?;
    Ok(format!("# {} with its `extends` resolved\n{body}", path.display()))
}

fn resolve_extends(path: &Path, mut table: toml::Table, chain: &mut Vec<PathBuf>) -> Result<toml::Table> {
    let what = format!("config {}", path.display());
    let here = std::fs::canonicalize(path).map_err(|e| Error::io(path, e))?;
    if chain.contains(&here) {
        return Err(Error::Config { what, detail: "`extends` leads back to this file (a circle)".into() });
    }
    if chain.len() >= MAX_EXTENDS_DEPTH {
        return Err(Error::Config {
            what,
            detail: format!("`extends` chains deeper than {MAX_EXTENDS_DEPTH} files"),
        });
    }
    chain.push(here);
    let Some(base) = table.remove("extends") else { return Ok(table) };
    let toml::Value::String(base) = base else {
        return Err(Error::Config {
            what,
            detail: "`extends` must be a string (a path to a TOML file)".into(),
        });
    };
    let base_path = path.parent().unwrap_or(Path::new(".")).join(&base);
    let base_text = read_config_text(&base_path)?;
    let base_table: toml::Table =
        parse_toml(&base_text, &format!("config {} (extended by {})", base_path.display(), path.display()))?;
    let mut merged = resolve_extends(&base_path, base_table, chain)?;
    merge_tables(&mut merged, table);
    Ok(merged)
}

/// Lays `over`'s keys over `base`'s: tables merge key by key, any other value replaces.
fn merge_tables(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_tables(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// Reads a JSON file into `T`.
pub fn read_json<T: serde::de::DeserializeOwned>(path: impl AsRef<Path>) -> Result<T> {
    let path = path.as_ref();
    let text = input::read_input(path, input::InputKind::Config)?;
    serde_json::from_slice(&text).map_err(Error::json(format!("JSON file {}", path.display())))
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

/// The commit of the toolkit's source tree that a results file belongs to, with `-dirty` when it
/// has uncommitted changes to tracked files (asked of `git`; "unknown" where there is no git or no
/// repository). The working folder's repository comes first when it is a checkout of this package
/// (the programs write their results there); else the folder the program was built from, where
/// it is still there. (Asking the working folder alone recorded "unknown" for a program run from
/// outside the clone; asking the build folder alone recorded another clone's commit for a binary
/// that clone had rebuilt in a shared target folder.)
pub fn git_commit() -> String {
    let run = |dir: &Path, args: &[&str]| {
        std::process::Command::new("git")
            .current_dir(dir)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let is_this_package = |top: &str| {
        std::fs::read_to_string(Path::new(top).join("Cargo.toml"))
            .is_ok_and(|t| t.lines().any(|l| l.trim() == concat!("name = \"", env!("CARGO_PKG_NAME"), "\"")))
    };
    let source = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = match run(Path::new("."), &["rev-parse", "--show-toplevel"]) {
        Some(top) if is_this_package(&top) => PathBuf::from(top),
        _ if source.join(".git").exists() => source.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let git = |args: &[&str]| run(&dir, args);
    match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(head) => {
            let dirty =
                git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
            if dirty { format!("{head}-dirty") } else { head }
        }
        None => "unknown".into(),
    }
}

/// The provenance line every results file ends with: the command, the commit (`-dirty` when
/// tracked files differ from it), the CPU and the wall time.
pub fn made_by(command: &str, wall_s: f64) -> String {
    format!("Made by `{command}` at commit {} on {}, {wall_s:.0} s wall.", git_commit(), cpu_model())
}

/// Memory the system can give a new job (Linux: `MemAvailable` of /proc/meminfo), in bytes;
/// `None` where it cannot be read.
pub fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// A size for a message, in the unit that shows it (GiB, MiB or KiB).
fn gib(bytes: f64) -> String {
    let (g, m) = ((1u64 << 30) as f64, (1u64 << 20) as f64);
    if bytes >= 0.1 * g {
        format!("{:.1} GiB", bytes / g)
    } else if bytes >= 0.1 * m {
        format!("{:.1} MiB", bytes / m)
    } else {
        format!("{:.1} KiB", bytes / 1024.0)
    }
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

#[cfg(test)]
mod tests {
    #[test]
    fn extends_lays_a_variants_keys_over_its_base_and_refuses_circles() {
        use super::{read_toml, read_toml_text};
        let dir = std::env::temp_dir().join(format!("ngdf-extends-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        std::fs::write(dir.join("base.toml"), "a = 1\nb = 2\n[t]\nx = 1\ny = 2\n").unwrap();
        std::fs::write(dir.join("sub/v.toml"), "extends = \"../base.toml\"\nb = 3\n[t]\ny = 4\n").unwrap();
        let merged: toml::Table = read_toml(dir.join("sub/v.toml")).unwrap();
        let want: toml::Table = toml::from_str("a = 1\nb = 3\n[t]\nx = 1\ny = 4\n").unwrap();
        assert_eq!(merged, want);
        // A config without `extends` comes back byte for byte.
        assert_eq!(read_toml_text(dir.join("base.toml")).unwrap(), "a = 1\nb = 2\n[t]\nx = 1\ny = 2\n");
        std::fs::write(dir.join("c1.toml"), "extends = \"c2.toml\"\n").unwrap();
        std::fs::write(dir.join("c2.toml"), "extends = \"c1.toml\"\n").unwrap();
        let e = read_toml_text(dir.join("c1.toml")).unwrap_err().to_string();
        assert!(e.contains("circle"), "{e}");
        std::fs::write(dir.join("bad.toml"), "extends = 3\n").unwrap();
        let e = read_toml_text(dir.join("bad.toml")).unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("must be a string"), "{e}");
        std::fs::write(dir.join("gone.toml"), "extends = \"nowhere.toml\"\n").unwrap();
        let e = read_toml_text(dir.join("gone.toml")).unwrap_err().to_string();
        assert!(e.contains("nowhere.toml"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_size_in_a_message_is_never_shown_as_zero() {
        assert_eq!(super::gib(3.0 * (1u64 << 30) as f64), "3.0 GiB");
        assert_eq!(super::gib(20.0 * (1u64 << 20) as f64), "20.0 MiB");
        assert_eq!(super::gib(5000.0), "4.9 KiB");
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Small {
        a: u32,
    }

    #[test]
    fn a_toml_error_names_the_line_and_cuts_a_huge_value() {
        let huge = format!("a = 1\nb = \"{}", "x".repeat(10_000_000));
        let e = super::parse_toml::<Small>(&huge, "config c.toml").unwrap_err().to_string();
        assert!(
            e.starts_with("config c.toml: line 2") && e.len() < 400,
            "{} bytes: {}",
            e.len(),
            &e[..200.min(e.len())]
        );
        // A value of the wrong type is quoted by the parser's own message: cut too.
        let wrong = format!("a = \"{}\"\n", "y".repeat(3_000_000));
        let e = super::parse_toml::<Small>(&wrong, "c.toml").unwrap_err().to_string();
        assert!(e.contains("line 1") && e.len() < 600, "{} bytes", e.len());
        let e = super::parse_toml::<Small>("a = \"one\"\n", "c.toml").unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("a = \"one\""), "{e}");
        let e = super::parse_toml::<Small>("a = 1\nz = 2\n", "c.toml").unwrap_err().to_string();
        assert!(e.contains("z"), "{e}");
    }
}
