//! The bodies of the fuzz targets (`fuzz/`, cargo-fuzz on nightly Rust: `scripts/fuzz.sh`), here
//! so that the main build compiles them against the library as it is and the suite runs them
//! on mutations of their seeds (`tests/suite/probe.rs`) on stable Rust. Each must answer, never
//! panic; a panic is what the fuzzing looks for.

use crate::objects::import::{ImportOptions, parse_mesh_bytes, repair_mesh};
use crate::{Error, Result};

/// How many config readers [`config_reader`] chooses among.
pub const CONFIG_READERS: u8 = 5;

/// The config reader `which % CONFIG_READERS` on `text`: the job config, Table I's config, the
/// reach settings (planner, goal sets, execution, cameras), the encoder pretraining's, a job
/// plan's JSON; each value read is checked. `Ok` for a sound config, else its error.
pub fn config_reader(which: u8, text: &str) -> Result<()> {
    match which % CONFIG_READERS {
        0 => crate::jobs::JobConfig::from_toml(text, "fuzz").map(drop),
        1 => crate::pipeline::table1::Table1Config::from_toml(text, "fuzz").map(drop),
        2 => crate::io::parse_toml::<crate::eval::ReachOptions>(text, "fuzz").and_then(|o| o.check()),
        3 => crate::io::parse_toml::<crate::model::pretrain::artifact::PretrainConfig>(text, "fuzz")
            .and_then(|c| c.check()),
        _ => serde_json::from_str::<crate::jobs::Plan>(text)
            .map(drop)
            .map_err(|e| Error::invalid("plan", e.to_string())),
    }
}

/// The longest error [`config_reader`] may give for an input of `len` bytes: a value is quoted
/// cut, never whole.
pub fn config_error_cap(len: usize) -> usize {
    4096 + len.min(4096)
}

/// The OBJ (`format` even) or STL (odd) import path on `bytes`: parsing, then repair and
/// checks.
pub fn mesh_import(format: u8, bytes: &[u8]) {
    let ext = if format & 1 == 0 { "obj" } else { "stl" };
    if let Ok(mesh) = parse_mesh_bytes(bytes, ext, "fuzz input") {
        let _ = repair_mesh(mesh, &ImportOptions::default(), "fuzz input");
    }
}
