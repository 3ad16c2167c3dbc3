//! Makes every binary of this package (the CLI, tests, benches) find the provisioned MuJoCo
//! at run time through an rpath, and fails early with the fix when it is missing.

use std::path::PathBuf;

/// The MuJoCo version mujoco-rs 7.0.0 was written for; scripts/setup-mujoco.sh provisions it.
const MUJOCO_VERSION: &str = "3.17.0";

fn main() {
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
