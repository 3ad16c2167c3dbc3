//! The field itself: devices for candle (the encoder and the NGDF network come here).

use candle_core::Device;

use crate::Result;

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
