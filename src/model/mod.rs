//! The field itself, in candle: the shape encoder, the NGDF network, training, checkpoints and
//! the inference API the evaluation and the planner call.
//!
//! The stages: [`encoder`] (clouds -> latents; pretrained by [`occupancy`]) and [`ngdf`] (pose +
//! latent -> distances), trained by [`train`] into checkpoints; [`field::Field`] answers
//! distances and pose gradients for a cloud.

pub mod adam;
pub mod checkpoint;
pub mod encoder;
pub mod field;
pub mod init;
pub mod ngdf;
pub mod occupancy;
pub mod train;
pub mod vn;

use candle_core::Device;

use crate::{Error, Result};

/// The device models run on: the first CUDA GPU when built with the `cuda` feature and one is
/// present, else the CPU.
pub fn default_device() -> Result<Device> {
    #[cfg(feature = "cuda")]
    {
        if candle_core::utils::cuda_is_available() {
            return Device::new_cuda(0).map_err(|e| crate::Error::invalid("CUDA device 0", e.to_string()));
        }
    }
    Ok(Device::Cpu)
}

/// A one-line description of a device, for logs and `ngdf info`.
pub fn describe_device(device: &Device) -> String {
    match device {
        Device::Cpu => format!(
            "cpu ({} threads; avx: {}, f16c: {})",
            rayon::current_num_threads(),
            candle_core::utils::with_avx(),
            candle_core::utils::with_f16c()
        ),
        Device::Cuda(_) => "cuda:0".to_string(),
        Device::Metal(_) => "metal".to_string(),
    }
}

/// Wraps a candle error with what was being done (candle's own message names the op and shapes).
pub(crate) fn candle_err(what: impl std::fmt::Display) -> impl Fn(candle_core::Error) -> Error {
    let what = what.to_string();
    move |e| Error::invalid(format!("tensor computation ({what})"), e.to_string())
}
