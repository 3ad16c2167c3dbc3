//! The level-set optimiser on the full network: 50 queries x 3000 Adam steps on one object's
//! cloud (weights from the seed: the speed does not depend on them). Prints a table.
//!
//! `RAYON_NUM_THREADS=2 cargo bench --bench levelset` (NGDF_BENCH_QUICK=1: 300 steps).

ngdf::use_mimalloc!();

use std::time::Instant;

#[path = "common/mod.rs"]
mod common;

use nalgebra::Point3;
use ngdf::eval::{LevelSetOptions, optimise_poses};
use ngdf::geometry::random::uniform_pose_in_ball;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn main() {
    let steps = if std::env::var_os("NGDF_BENCH_QUICK").is_some() { 300 } else { 3000 };
    let dir = std::env::temp_dir().join(format!("ngdf-bench-levelset-{}", std::process::id()));
    let model = common::seeded_field_model(&dir);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let cloud: Vec<Point3<f64>> = (0..1500)
        .map(|_| ngdf::geometry::random::uniform_in_ball(&mut rng, &Point3::origin(), 0.05))
        .collect();
    let field = model.for_cloud(&cloud).expect("field");
    let queries: Vec<_> = (0..50).map(|_| uniform_pose_in_ball(&mut rng, &Point3::origin(), 0.5)).collect();
    let start = Instant::now();
    let out =
        optimise_poses(&field, &queries, &LevelSetOptions { steps, record_every: 0, ..Default::default() })
            .expect("optimise");
    let secs = start.elapsed().as_secs_f64();
    std::hint::black_box(out);
    println!("| network | queries | steps | seconds | steps/s |");
    println!("|---|---|---|---|---|");
    println!("| 8 x 512 | 50 | {steps} | {secs:.1} | {:.0} |", steps as f64 / secs);
    let _ = std::fs::remove_dir_all(&dir);
}
