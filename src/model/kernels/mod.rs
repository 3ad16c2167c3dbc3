//! Hand-written CPU kernels of the two fast paths (the fused training step and the frozen
//! field's evaluator): the threaded matrix product ([`matmul`]), the product of a few rows
//! ([`few`]), the one-pose row kernels ([`rows`]) and the scalar softplus. Each has its reference in candle and a test against it
//! beside the fast path that uses it.

pub mod few;
pub mod matmul;
pub mod rows;

/// `softplus` (`crate::model::net::ngdf::softplus`) of one f32, by the same formula (the
/// hand-written paths match the tensor one): `max(x, 0) + ln(1 + e^-|x|)`.
#[inline]
pub fn softplus_f32(x: f32) -> f32 {
    x.max(0.0) + (1.0 + (-x.abs()).exp()).ln()
}
