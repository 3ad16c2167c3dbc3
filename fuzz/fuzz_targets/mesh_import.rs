//! The OBJ/STL import path on arbitrary bytes (`ngdf::fuzzing::mesh_import`): parsing, then
//! repair and checks. It must answer with a mesh or an error, never panic. The first byte picks
//! the format.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&format, bytes)) = data.split_first() else { return };
    ngdf::fuzzing::mesh_import(format, bytes);
});
