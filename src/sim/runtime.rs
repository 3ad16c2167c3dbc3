//! The MuJoCo library as loaded at run time.

use std::sync::OnceLock;

use crate::{Error, Result};

/// The MuJoCo version the mujoco-rs bindings were generated for, as "major.minor.patch".
pub fn expected_version() -> String {
    let v = mujoco_rs::mujoco_c::mjVERSION_HEADER;
    format!("{}.{}.{}", v / 1_000_000, (v / 1000) % 1000, v % 1000)
}

/// The version string that the loaded MuJoCo library reports (`mj_versionString`).
pub fn linked_version() -> String {
    // SAFETY: mj_versionString returns a pointer to a static NUL-terminated string.
    let s = unsafe { std::ffi::CStr::from_ptr(mujoco_rs::mujoco_c::mj_versionString()) };
    s.to_string_lossy().into_owned()
}

/// The folder the build linked MuJoCo from (and put in the binaries' rpath).
pub const LIB_DIR: &str = env!("NGDF_MUJOCO_LIB_DIR");

/// Checks once per process that the loaded MuJoCo is the expected version, and installs the
/// hook that sends MuJoCo's warnings to `tracing`. Cheap after the first call.
///
/// Every function of this crate that creates MuJoCo objects calls this first; call it yourself
/// only when using mujoco-rs directly.
pub fn ensure() -> Result<()> {
    static CHECK: OnceLock<Result<(), (String, String)>> = OnceLock::new();
    let outcome = CHECK.get_or_init(|| {
        // SAFETY: mj_version is a pure query.
        let linked = unsafe { mujoco_rs::mujoco_c::mj_version() } as u32;
        if linked != mujoco_rs::mujoco_c::mjVERSION_HEADER {
            return Err((linked_version(), expected_version()));
        }
        // SAFETY: OnceLock runs this closure on one thread while every other caller of
        // `ensure` waits, and all MuJoCo use in this crate happens after `ensure` returns.
        unsafe { mujoco_rs::prelude::install_logging_hook() };
        Ok(())
    });
    outcome.clone().map_err(|(linked, expected)| Error::MujocoVersion { linked, expected })
}
