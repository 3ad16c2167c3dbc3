//! The field itself, in candle: the shape encoder, the NGDF network, training, checkpoints and
//! the inference API the evaluation and the planner call. One folder a stage:
//!
//! - [`net`]: the networks (the NGDF, the vector-neuron encoder, the occupancy decoder).
//! - [`train`]: training runs -> checkpoints (settings, run policy, loop, engines, log, the
//!   checkpoint artifact).
//! - [`pretrain`]: the encoder's occupancy pretraining -> a pretrained encoder.
//! - [`infer`]: a checkpoint as a field answering distances and pose gradients for a cloud.
//! - [`kernels`]: the hand-written CPU kernels of the two fast paths; [`optim`]: Adam and the
//!   learning-rate schedule both trainings use; [`tensors`]: named tensors on disk.
//!
//! The interface types are re-exported here.

pub mod infer;
pub mod kernels;
pub mod net;
pub mod optim;
pub mod pretrain;
pub mod tensors;
pub mod train;

pub use infer::field::{Field, FieldModel};
pub use net::ngdf::{NgdfConfig, PoseInput};
pub use pretrain::artifact::{PretrainConfig, PretrainedEncoder};
pub use train::checkpoint::{EncoderSpec, NgdfCheckpoint};
pub use train::config::TrainOptions;
pub use train::run::TrainingRun;

use candle_core::Device;

use crate::{Error, Result};

/// The device models run on: the first CUDA GPU when built with the `cuda` feature and one is
/// present, else the CPU.
pub fn default_device() -> Result<Device> {
    #[cfg(feature = "cuda")]
    {
        if candle_core::utils::cuda_is_available() {
            return Device::new_cuda(0)
                .map_err(|source| crate::Error::Tensor { what: "CUDA device 0".into(), source });
        }
    }
    Ok(Device::Cpu)
}

/// Makes the CPU treat subnormal floats as zero (x86-64's FTZ and DAZ) on the calling thread,
/// on every thread it starts afterwards (threads inherit the setting), and on candle's thread
/// pool. A trained NGDF drives its softplus outputs towards zero, so backpropagated gradients
/// fall below f32's smallest normal number, and each such operand costs the CPU a microcode
/// assist: late in a run an epoch took 51 s instead of 39 s without this. Values under 1.2e-38
/// change nothing that is learned (the same run's validation loss agreed to 4 digits). Programs call it first thing in `main` (before any thread pool exists);
/// training and the field call it too. A no-op on other architectures.
pub fn flush_subnormals() {
    fn this_thread() {
        #[cfg(target_arch = "x86_64")]
        {
            const FTZ_DAZ: u32 = (1 << 15) | (1 << 6);
            let mut csr: u32 = 0;
            // SAFETY: stmxcsr/ldmxcsr only read and write the SSE control register (and the
            // 4 bytes of `csr`); setting FTZ and DAZ changes rounding of subnormals, nothing else.
            unsafe {
                std::arch::asm!("stmxcsr [{}]", in(reg) &mut csr, options(nostack, preserves_flags));
                csr |= FTZ_DAZ;
                std::arch::asm!("ldmxcsr [{}]", in(reg) &csr, options(nostack, preserves_flags, readonly));
            }
        }
    }
    this_thread();
    candle_core::utils::with_threadpool(|| rayon::broadcast(|_| this_thread()));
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
    move |source| Error::Tensor { what: what.clone(), source }
}

/// The variables of a varmap, with their names.
pub fn named_vars(varmap: &candle_nn::VarMap) -> Vec<(String, candle_core::Var)> {
    let data = varmap.data().lock().expect("varmap lock");
    let mut v: Vec<(String, candle_core::Var)> = data.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[cfg(test)]
mod tests {
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn subnormals_become_zero_after_flush_subnormals() {
        let tiny = std::hint::black_box(1e-39f32);
        assert!(tiny.is_subnormal());
        super::flush_subnormals();
        // DAZ reads the subnormal operand as zero; FTZ flushes a subnormal result.
        assert_eq!(std::hint::black_box(tiny) * 1.0, 0.0);
        assert_eq!(std::hint::black_box(1e-30f32) * std::hint::black_box(1e-10f32), 0.0);
        let in_pool = candle_core::utils::with_threadpool(|| std::hint::black_box(tiny) * 1.0);
        assert_eq!(in_pool, 0.0);
    }
}
