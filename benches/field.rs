//! The frozen field's value and pose gradient (what the planner and the level set call), for
//! Table II's 4 x 256 network and the paper's 8 x 512, batch 1 to 256: the evaluator
//! (`model::infer::fast`: the one-pose kernel, the few-row product, the `gemm` crate) beside
//! candle's frozen network (the reference), and f16 weights where the one-pose kernel reads
//! them. Weights seeded (the speed does not depend on them); prints tables.
//!
//! `cargo bench --bench field` (RAYON_NUM_THREADS sets the threads, default all;
//! NGDF_BENCH_SECONDS the seconds per cell, default 1; NGDF_FIELD_MODEL=DIR adds f16's error on
//! a trained checkpoint).

ngdf::use_mimalloc!();

use std::time::Instant;

#[path = "common/mod.rs"]
mod common;

use nalgebra::Point3;
use ngdf::geometry::random::uniform_pose_in_ball;
use ngdf::model::infer::fast::{FEW_MAX_BATCH, SPARSE_MAX_BATCH};
use ngdf::model::net::ngdf::NgdfConfig;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Calls per second of `f` over about `seconds`.
fn rate(seconds: f64, mut f: impl FnMut()) -> f64 {
    f();
    let began = Instant::now();
    let mut calls = 0usize;
    while began.elapsed().as_secs_f64() < seconds {
        f();
        calls += 1;
    }
    calls as f64 / began.elapsed().as_secs_f64()
}

fn poses(rng: &mut ChaCha8Rng, n: usize) -> Vec<[f64; 7]> {
    (0..n).map(|_| ngdf::geometry::pose::to_raw(&uniform_pose_in_ball(rng, &Point3::origin(), 0.5))).collect()
}

/// One hidden layer's product (`rows` x `k` times `k` x `k`) by the few-row kernel and by
/// gemm, rows 1 to 16: where the evaluator's crossing belongs.
fn products(seconds: f64) {
    use ngdf::model::kernels::{few, matmul::matmul};
    let threads = candle_core::utils::get_num_threads();
    println!("\nOne hidden layer's product, us/call (the few-row kernel / gemm on {threads} threads)\n");
    println!("| rows | 256 x 256: few | gemm | 512 x 512: few | gemm |");
    println!("|---|---|---|---|---|");
    for rows in 1..=16 {
        let mut cells = Vec::new();
        for k in [256usize, 512] {
            let x: Vec<f32> = (0..rows * k).map(|i| (i % 17) as f32 * 0.1 - 0.8).collect();
            let w: Vec<f32> = (0..k * k).map(|i| (i % 13) as f32 * 0.01 - 0.06).collect();
            let mut out = vec![0f32; rows * k];
            let packed = few::Packed::new(k, k, &w);
            let f = rate(seconds * 0.25, || few::product(rows, &x, &packed, &mut out));
            let g = rate(seconds * 0.25, || {
                matmul(threads, (rows, k, k), &mut out, (1, k), &x, (1, k), &w, (1, k))
            });
            cells.push(format!("{:.2} | {:.2}", 1e6 / f, 1e6 / g));
        }
        println!("| {rows} | {} |", cells.join(" | "));
    }
}

fn main() {
    ngdf::model::flush_subnormals();
    let seconds: f64 = std::env::var("NGDF_BENCH_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(1.0);
    println!(
        "machine: {}; {} threads; the evaluator: one-pose kernel up to batch {SPARSE_MAX_BATCH}, the few-row product below {FEW_MAX_BATCH}, gemm above",
        ngdf::io::cpu_model(),
        candle_core::utils::get_num_threads()
    );
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for (name, config) in [
        ("4 x 256 (Table II's)", NgdfConfig { layers: 4, hidden: 256, ..NgdfConfig::default() }),
        ("8 x 512 (the paper's)", NgdfConfig::default()),
    ] {
        let dir = std::env::temp_dir().join(format!("ngdf-bench-field-{}", std::process::id()));
        let model = common::seeded_model_of(&dir, config);
        let field = model.for_cloud(&[Point3::origin()]).expect("field");
        let half = field.evaluator_with_half_weights().expect("half");
        println!("\nField value + pose gradient, {name}\n");
        println!(
            "| batch | evaluator us/call | poses/s | f16 us/call | f16 poses/s | candle us/call | candle poses/s | evaluator / candle |"
        );
        println!("|---|---|---|---|---|---|---|---|");
        for batch in [1, 2, 4, 8, 16, 31, 50, 256] {
            let poses = poses(&mut rng, batch);
            let mut inputs = Vec::new();
            field.network_inputs(&poses, &mut inputs).expect("inputs");
            let mut d = vec![[0f32; 5]; batch];
            let mut g = vec![0f32; inputs.len()];
            let fast =
                rate(seconds, || field.evaluator().evaluate_into(&inputs, &mut d, &mut g).expect("evaluate"));
            let f16 = (batch <= SPARSE_MAX_BATCH)
                .then(|| rate(seconds, || half.evaluate_into(&inputs, &mut d, &mut g).expect("evaluate")));
            let slow = rate(seconds, || {
                std::hint::black_box(field.evaluate_raw_reference(&poses).expect("evaluate"));
            });
            println!(
                "| {batch} | {:.1} | {:.0} | {} | {} | {:.1} | {:.0} | {:.2}x |",
                1e6 / fast,
                fast * batch as f64,
                f16.map_or("-".into(), |r| format!("{:.1}", 1e6 / r)),
                f16.map_or("-".into(), |r| format!("{:.0}", r * batch as f64)),
                1e6 / slow,
                slow * batch as f64,
                fast / slow
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    products(seconds);
    match std::env::var_os("NGDF_FIELD_MODEL") {
        None => println!(
            "\nf16 accuracy on trained weights: set NGDF_FIELD_MODEL=DIR (a checkpoint folder) to measure it"
        ),
        Some(dir) => {
            let trained = ngdf::model::infer::field::FieldModel::load(&dir).expect("trained model");
            let tf = trained.for_cloud(&[Point3::origin()]).expect("field");
            let mut inputs = Vec::new();
            tf.network_inputs(&poses(&mut rng, 10_000), &mut inputs).expect("inputs");
            let err = tf.evaluator().half_precision_error(&inputs).expect("compare");
            println!(
                "\nf16 against f32 on trained weights ({}; {} poses uniform in the 0.5 m ball)\n",
                std::path::Path::new(&dir).display(),
                err.poses
            );
            println!("| max distance error (m) | gradient relative error: max | p99 | median |");
            println!("|---|---|---|---|");
            println!(
                "| {:.2e} | {:.2e} | {:.2e} | {:.2e} |",
                err.max_distance_error_m,
                err.max_gradient_relative_error,
                err.p99_gradient_relative_error,
                err.median_gradient_relative_error
            );
            let pass = err.max_distance_error_m <= 1e-4 && err.max_gradient_relative_error <= 1e-2;
            println!(
                "\nthe test (distances within 1e-4 m, gradients within 1e-2 relative on every pose): {}",
                if pass { "passed" } else { "failed" }
            );
        }
    }
}
