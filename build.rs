//! Makes every binary of this package (the CLI, tests, benches) find the provisioned MuJoCo
//! at run time through an rpath, and fails early with the fix when it is missing.

use std::path::PathBuf;

/// The MuJoCo version mujoco-rs 7.0.0 was written for; scripts/setup-mujoco.sh provisions it.
const MUJOCO_VERSION: &str = "3.17.0";

/// The code cells of notebooks/NAME.ipynb as one Rust block (OUT_DIR/notebook_NAME.rs) for
/// tests/suite/notebooks.rs, so that the suite compiles and runs the notebook's code (evcxr's
/// `:` commands dropped).
fn extract_notebook(name: &str) {
    let path = format!("notebooks/{name}.ipynb");
    println!("cargo::rerun-if-changed={path}");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path} is not readable: {e}"));
    let nb: serde_json::Value =
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path} is not JSON: {e}"));
    let mut code = String::from("{\n");
    for cell in nb["cells"].as_array().expect("cells") {
        if cell["cell_type"] != "code" {
            continue;
        }
        let source: String = match &cell["source"] {
            serde_json::Value::Array(lines) => lines.iter().filter_map(|l| l.as_str()).collect(),
            serde_json::Value::String(s) => s.clone(),
            _ => String::new(),
        };
        for line in source.lines().filter(|l| !l.trim_start().starts_with(':')) {
            code.push_str(line);
            code.push('\n');
        }
    }
    code.push_str("}\n");
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"))
        .join(format!("notebook_{name}.rs"));
    std::fs::write(out, code).expect("OUT_DIR is writable");
}

fn main() {
    for name in ["pipeline", "planning", "shape_conditioning", "realworld"] {
        extract_notebook(name);
    }
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    println!("cargo::rerun-if-changed=build.rs");
    let dir = match std::env::var_os("MUJOCO_DYNAMIC_LINK_DIR") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"))
            .join(".mujoco/lib"),
    };
    let lib = dir.join(format!("libmujoco.so.{MUJOCO_VERSION}"));
    println!("cargo::rerun-if-changed={}", lib.display());
    if !lib.is_file() {
        // A build script can only report by failing; this message is what cargo prints.
        eprintln!(
            "error: MuJoCo {MUJOCO_VERSION} is not provisioned: {} does not exist.\n\
             Run `scripts/setup-mujoco.sh` from the repository root (it fetches the PyPI wheel \
             `mujoco=={MUJOCO_VERSION}` and unpacks the library into .mujoco/).",
            lib.display()
        );
        std::process::exit(1);
    }
    println!("cargo::rustc-env=NGDF_MUJOCO_LIB_DIR={}", dir.display());
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", dir.display());
}
