//! The OBJ/STL import path on arbitrary bytes: parsing, then repair and checks. It must answer
//! with a mesh or an error, never panic. The first byte picks the format.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ngdf::objects::import::{ImportOptions, parse_mesh_bytes, repair_mesh};

fuzz_target!(|data: &[u8]| {
    let Some((&format, bytes)) = data.split_first() else { return };
    let ext = if format & 1 == 0 { "obj" } else { "stl" };
    if let Ok(mesh) = parse_mesh_bytes(bytes, ext, "fuzz input") {
        let _ = repair_mesh(mesh, &ImportOptions::default(), "fuzz input");
    }
});
