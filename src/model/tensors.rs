//! Named tensors on disk: one safetensors file, written atomically. Checkpoints and the
//! pretrained encoder store their variables (and Adam's moments) this way.

use std::collections::HashMap;
use std::path::Path;

use candle_core::{Device, Tensor};

use crate::model::candle_err;
use crate::{Error, Result};

/// Writes named tensors to a safetensors file atomically.
pub fn save_tensors(path: impl AsRef<Path>, tensors: &HashMap<String, Tensor>) -> Result<()> {
    let path = path.as_ref();
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    crate::io::create_folder(dir)?;
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".tmp{}", std::process::id()));
    candle_core::safetensors::save(tensors, &tmp)
        .map_err(candle_err(format!("saving {}", path.display())))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

/// Reads a safetensors file.
pub fn load_tensors(path: impl AsRef<Path>, device: &Device) -> Result<HashMap<String, Tensor>> {
    let path = path.as_ref();
    if !path.is_file() {
        return Err(Error::io(path, std::io::Error::new(std::io::ErrorKind::NotFound, "no such file")));
    }
    candle_core::safetensors::load(path, device).map_err(candle_err(format!("reading {}", path.display())))
}
