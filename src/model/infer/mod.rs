//! Inference: a trained model as a field ([`field`]: distances and pose gradients for a cloud),
//! the network frozen for one latent ([`frozen`], the candle reference) and the evaluator
//! without candle built from it ([`fast`]).

pub mod fast;
pub mod field;
pub mod frozen;
