//! What several benches share: the full NGDF network with seeded weights, saved and loaded
//! back as the optimisers use it (the speed does not depend on the weights).

use candle_nn::{VarBuilder, VarMap};
use ngdf::model::infer::field::FieldModel;
use ngdf::model::named_vars;
use ngdf::model::net::init::seeded_init;
use ngdf::model::net::ngdf::{NgdfConfig, NgdfNet};
use ngdf::model::train::checkpoint::{EncoderSpec, NgdfCheckpoint};
use ngdf::model::train::config::TrainOptions;

/// The default 8 x 512 network with weights from seed 0, through a checkpoint in `dir`.
#[allow(dead_code)]
pub fn seeded_field_model(dir: &std::path::Path) -> FieldModel {
    seeded_model_of(dir, NgdfConfig::default())
}

/// The network of `config` with weights from seed 0, through a checkpoint in `dir`.
pub fn seeded_model_of(dir: &std::path::Path, config: NgdfConfig) -> FieldModel {
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, candle_core::DType::F32, &candle_core::Device::Cpu);
    let _net = NgdfNet::new(config, vb).expect("net");
    seeded_init(&varmap, "", 0).expect("init");
    let tensors = named_vars(&varmap).into_iter().map(|(n, v)| (n, v.as_tensor().clone())).collect();
    let mut ckpt = NgdfCheckpoint::new(
        config,
        EncoderSpec::Constant { channels: 256 },
        vec![],
        TrainOptions { augment_prob: 0.0, ..TrainOptions::default() },
    );
    ckpt.save(dir, &tensors, None).expect("save");
    FieldModel::load(dir).expect("load")
}
