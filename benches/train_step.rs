//! The NGDF network on this machine: train-step samples per second (forward, backward, Adam)
//! for the 8 x 512 network at batch 20 and 256, beside PyTorch on the same network, batch and
//! threads (benches/pytorch_train_step.py; skipped with a message where PyTorch is missing), and
//! pose-gradient calls per second at batch 1 and 50. Prints a table.
//!
//! `cargo bench --bench train_step` (RAYON_NUM_THREADS sets the threads, default 2;
//! NGDF_PYTHON the interpreter, default ~/.cache/ngdf/torch-venv/bin/python, else python3).

ngdf::use_mimalloc!();

use std::time::Instant;

#[path = "common/mod.rs"]
mod common;

use candle_core::{Device, Module, Tensor};
use candle_nn::{VarBuilder, VarMap};
use nalgebra::Point3;
use ngdf::geometry::random::uniform_pose_in_ball;
use ngdf::model::adam::{Adam, AdamParams};
use ngdf::model::init::seeded_init;
use ngdf::model::ngdf::{NgdfConfig, NgdfNet};
use ngdf::model::train::named_vars;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const SECONDS: f64 = 4.0;

fn candle_samples_per_s(batch: usize) -> f64 {
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, candle_core::DType::F32, &Device::Cpu);
    let net = NgdfNet::new(NgdfConfig::default(), vb).expect("net");
    seeded_init(&varmap, "", 0).expect("init");
    let mut adam = Adam::new(named_vars(&varmap), AdamParams::default()).expect("adam");
    let x = Tensor::randn(0f32, 1.0, (batch, 775), &Device::Cpu).expect("x");
    let y = Tensor::rand(0f32, 1.0, (batch, 5), &Device::Cpu).expect("y");
    let mut step = || {
        let loss = (net.forward(&x).unwrap() - &y).unwrap().abs().unwrap().mean_all().unwrap();
        adam.step(&loss.backward().unwrap()).unwrap();
    };
    for _ in 0..5 {
        step();
    }
    let (start, mut steps) = (Instant::now(), 0);
    while start.elapsed().as_secs_f64() < SECONDS {
        step();
        steps += 1;
    }
    (steps * batch) as f64 / start.elapsed().as_secs_f64()
}

fn python() -> String {
    if let Ok(p) = std::env::var("NGDF_PYTHON") {
        return p;
    }
    let venv = std::path::PathBuf::from(std::env::var("HOME").unwrap_or_default())
        .join(".cache/ngdf/torch-venv/bin/python");
    if venv.is_file() { venv.display().to_string() } else { "python3".into() }
}

fn main() {
    let threads: usize = std::env::var("RAYON_NUM_THREADS").ok().and_then(|t| t.parse().ok()).unwrap_or(2);
    println!("NGDF network 775 -> 8 x 512 -> 5, L1 + Adam, {threads} threads, {SECONDS} s per row\n");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/pytorch_train_step.py");
    let torch = std::process::Command::new(python())
        .args([script, &threads.to_string(), &SECONDS.to_string(), "20", "256"])
        .env("OMP_NUM_THREADS", threads.to_string())
        .output();
    let torch_text = match &torch {
        Ok(out) => String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr),
        Err(e) => format!("skip: could not run {}: {e}", python()),
    };
    let torch_rate = |batch: usize| -> Option<f64> {
        torch_text.lines().find_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w.len() == 4 && w[0] == "batch" && w[1] == batch.to_string())
                .then(|| w[3].parse().ok())
                .flatten()
        })
    };
    println!("| batch | candle samples/s | PyTorch samples/s | candle / PyTorch |");
    println!("|---|---|---|---|");
    for batch in [20, 256] {
        let c = candle_samples_per_s(batch);
        match torch_rate(batch) {
            Some(t) => println!("| {batch} | {c:.0} | {t:.0} | {:.2} |", c / t),
            None => println!("| {batch} | {c:.0} | - | - |"),
        }
    }
    if let Some(line) = torch_text.lines().find(|l| l.starts_with("skip") || l.starts_with("torch")) {
        println!("\nPyTorch: {line}");
    }

    // Pose gradients through a saved and reloaded model, as the optimisers use it.
    let dir = std::env::temp_dir().join(format!("ngdf-bench-field-{}", std::process::id()));
    let model = common::seeded_field_model(&dir);
    let field = model.for_cloud(&[Point3::origin()]).expect("field");
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    println!("\n| pose-gradient batch | calls/s | poses/s |");
    println!("|---|---|---|");
    for batch in [1, 50] {
        let poses: Vec<_> =
            (0..batch).map(|_| uniform_pose_in_ball(&mut rng, &Point3::origin(), 0.5)).collect();
        let (start, mut calls) = (Instant::now(), 0);
        while start.elapsed().as_secs_f64() < SECONDS / 2.0 {
            std::hint::black_box(field.evaluate(&poses).expect("evaluate"));
            calls += 1;
        }
        let rate = calls as f64 / start.elapsed().as_secs_f64();
        println!("| {batch} | {rate:.0} | {:.0} |", rate * batch as f64);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
