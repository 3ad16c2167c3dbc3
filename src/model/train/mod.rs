//! Training an NGDF into checkpoints ([`checkpoint`], the artifact): the settings ([`config`]), the policy that decides a run
//! (new, resumed, replaced: [`run`]), the loop ([`trainer`]) over the prepared data ([`data`]),
//! the step's two engines ([`engine`]: candle's autograd with Adam, or the fused CPU step
//! [`fused`]) and the Parquet log ([`log`]).

pub mod checkpoint;
pub mod config;
pub mod data;
pub mod engine;
pub mod fused;
pub mod log;
pub mod run;
pub mod trainer;
