//! One step of the shape encoder's occupancy pretraining at the recipe's size
//! (`PretrainConfig::default()`: 6 clouds of 256 points, k = 10, width 64, 1024 occupancy
//! queries each, decoder 3 x 128; encoder, decoder, BCE, backward, Adam), with the
//! fused VN ops (the first layer with its mean over neighbours, the activations: what
//! pretraining runs) and with candle's tensor ops alone (`VnEncoder::with_reference_ops`, the
//! reference). Prints a table.
//!
//! `cargo bench --bench encoder` (RAYON_NUM_THREADS sets the threads).

ngdf::use_mimalloc!();

use std::time::Instant;

use candle_core::{Device, Module, Tensor};
use candle_nn::{VarBuilder, VarMap};
use ngdf::model::named_vars;
use ngdf::model::net::decoder::OccupancyDecoder;
use ngdf::model::net::encoder::{POINT_SCALE, VnEncoder, VnEncoderConfig};
use ngdf::model::net::init::{seeded_init, seeded_init_kaiming};
use ngdf::model::net::vn::{VnLinearLeakyRelu, edge_features, mean_over_neighbours};
use ngdf::model::optim::{Adam, AdamOptions};
use ngdf::model::pretrain::data::bce_with_logits;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    ngdf::model::flush_subnormals();
    let recipe = ngdf::model::pretrain::artifact::PretrainConfig::default();
    let (clouds, points, queries) = (recipe.batch, recipe.points, recipe.samples_per_step);
    let config: VnEncoderConfig = recipe.encoder;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut edges = Vec::new();
    for _ in 0..clouds {
        let cloud: Vec<[f32; 3]> = (0..points)
            .map(|_| {
                let v: [f32; 3] = std::array::from_fn(|_| rng.random_range(-1f32..1.0));
                let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-3);
                v.map(|x| x / n * 0.06 * POINT_SCALE)
            })
            .collect();
        edges.extend(edge_features(&cloud, config.k));
    }
    let edges = Tensor::from_vec(edges, (clouds, 3, 3, points * config.k), &Device::Cpu).expect("edges");
    let pts: Vec<f32> = (0..clouds * queries * 3).map(|_| rng.random_range(-0.1f32..0.1)).collect();
    let pts = Tensor::from_vec(pts, (clouds, queries, 3), &Device::Cpu).expect("points");
    let lab: Vec<f32> = (0..clouds * queries).map(|_| if rng.random_bool(0.3) { 1.0 } else { 0.0 }).collect();
    let lab = Tensor::from_vec(lab, (clouds, queries), &Device::Cpu).expect("labels");
    println!(
        "Encoder pretraining step: {clouds} clouds x {points} points (k = {}), {queries} queries each\n",
        config.k
    );
    println!("| VN ops | forward ms | backward ms | Adam ms | step ms |");
    println!("|---|---|---|---|---|");
    for fused in [false, true] {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, candle_core::DType::F32, &Device::Cpu);
        let encoder = VnEncoder::new(config, vb.pp("encoder")).expect("encoder");
        let decoder = OccupancyDecoder::new(
            config.latent,
            recipe.decoder_hidden,
            recipe.decoder_blocks,
            recipe.sdf_head(),
            vb.pp("decoder"),
        )
        .expect("decoder");
        seeded_init(&varmap, "decoder.", 0).expect("init");
        seeded_init_kaiming(&varmap, "encoder.", 0).expect("init");
        let mut adam =
            Adam::new(named_vars(&varmap), AdamOptions { lr: 1e-3, ..Default::default() }).expect("adam");
        let reference = encoder.with_reference_ops();
        let mut split = [0.0f64; 3];
        let steps = if fused { 10 } else { 4 };
        for s in 0..steps + 1 {
            let t0 = Instant::now();
            let latent = if fused { encoder.forward_edges(&edges) } else { reference.forward_edges(&edges) }
                .expect("encoder");
            let loss =
                bce_with_logits(&decoder.forward(&latent, &pts).expect("decoder"), &lab).expect("loss");
            std::hint::black_box(loss.to_scalar::<f32>().expect("loss"));
            let t1 = Instant::now();
            let grads = loss.backward().expect("backward");
            let t2 = Instant::now();
            adam.step(&grads).expect("adam");
            if s > 0 {
                split[0] += (t1 - t0).as_secs_f64();
                split[1] += (t2 - t1).as_secs_f64();
                split[2] += t2.elapsed().as_secs_f64();
            }
        }
        let ms = split.map(|t| 1e3 * t / steps as f64);
        println!(
            "| {} | {:.0} | {:.0} | {:.1} | {:.0} |",
            if fused { "fused VN ops" } else { "tensor ops (reference)" },
            ms[0],
            ms[1],
            ms[2],
            ms.iter().sum::<f64>()
        );
    }
    // The first layer alone (3 -> hidden channels and the mean over neighbours), forward and backward.
    println!("\n| first layer alone | forward ms | backward ms |");
    println!("|---|---|---|");
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, candle_core::DType::F32, &Device::Cpu);
    let layer = VnLinearLeakyRelu::new(3, config.hidden, 0.0, vb.pp("l")).expect("layer");
    seeded_init_kaiming(&varmap, "", 0).expect("init");
    let mut reference = layer.clone();
    reference.set_fused(false);
    let target = Tensor::randn(0f32, 1.0, (clouds, config.hidden, 3, points), &Device::Cpu).expect("target");
    for fused in [false, true] {
        let (mut f, mut b) = (0.0, 0.0);
        for _ in 0..3 {
            let t0 = Instant::now();
            let out = if fused {
                layer.forward_edges_mean(&edges, config.k)
            } else {
                reference.forward(&edges).and_then(|x| mean_over_neighbours(&x, config.k))
            }
            .expect("layer");
            let loss = (out * &target).and_then(|x| x.sum_all()).expect("loss");
            std::hint::black_box(loss.to_scalar::<f32>().expect("loss"));
            let t1 = Instant::now();
            std::hint::black_box(loss.backward().expect("backward"));
            f += (t1 - t0).as_secs_f64();
            b += t1.elapsed().as_secs_f64();
        }
        println!(
            "| {} | {:.0} | {:.0} |",
            if fused { "fused op" } else { "separate layers" },
            f * 1e3 / 3.0,
            b * 1e3 / 3.0
        );
    }
}
