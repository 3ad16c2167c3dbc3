//! The train step's two implementations behind one interface: candle's autograd with [`Adam`]
//! (the reference) and the fused CPU step ([`FusedNgdf`]), chosen by `TrainOptions::engine`.

use crate::Result;
use crate::model::optim::Adam;
use crate::model::train::fused::FusedNgdf;
pub use crate::model::train::log::{LogRow, read_log};
use candle_core::Tensor;

/// The train step's implementation (`TrainOptions::engine`).
pub(crate) enum Engine {
    /// candle's autograd and [`Adam`]; the loss of the batch whose backward pass is due.
    Reference(Adam, Option<Tensor>),
    /// [`FusedNgdf`].
    Fused(Box<FusedNgdf>),
}

impl Engine {
    pub(crate) fn steps(&self) -> u64 {
        match self {
            Engine::Reference(adam, _) => adam.steps(),
            Engine::Fused(f) => f.steps(),
        }
    }

    pub(crate) fn lr(&self) -> f64 {
        match self {
            Engine::Reference(adam, _) => adam.params.lr,
            Engine::Fused(f) => f.lr(),
        }
    }

    pub(crate) fn set_lr(&mut self, lr: f64) {
        match self {
            Engine::Reference(adam, _) => adam.params.lr = lr,
            Engine::Fused(f) => f.set_lr(lr),
        }
    }

    pub(crate) fn state(&self) -> Result<std::collections::HashMap<String, Tensor>> {
        match self {
            Engine::Reference(adam, _) => adam.state(),
            Engine::Fused(f) => f.state(),
        }
    }

    pub(crate) fn load_state(&mut self, state: &std::collections::HashMap<String, Tensor>) -> Result<()> {
        match self {
            Engine::Reference(adam, _) => adam.load_state(state),
            Engine::Fused(f) => f.load_state(state),
        }
    }
}
