//! The level-set optimiser on the full network: 50 queries x 3000 Adam steps on one object's
//! cloud (weights from the seed: the speed does not depend on them), with the field evaluator
//! (`model::infer::fast`, what `Field` uses) and with candle's frozen network (the reference).
//! Prints a table.
//!
//! `RAYON_NUM_THREADS=2 cargo bench --bench levelset` (NGDF_BENCH_QUICK=1: 300 steps).

ngdf::use_mimalloc!();

use std::time::Instant;

#[path = "common/mod.rs"]
mod common;

use nalgebra::Point3;
use ngdf::eval::{LevelSetOptions, optimise_poses};
use ngdf::geometry::PoseField;
use ngdf::geometry::random::uniform_pose_in_ball;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The field through candle's frozen network.
struct Reference<'a>(&'a ngdf::model::infer::field::Field<'a>);

impl PoseField for Reference<'_> {
    fn mean_distance_and_gradient(&self, poses: &[[f64; 7]]) -> ngdf::Result<Vec<(f64, [f64; 7])>> {
        let out = self.0.evaluate_raw_reference(poses)?;
        Ok(out.distances.iter().zip(out.gradients).map(|(d, g)| (d.iter().sum::<f64>() / 5.0, g)).collect())
    }
}

fn main() {
    ngdf::model::flush_subnormals();
    let steps = if std::env::var_os("NGDF_BENCH_QUICK").is_some() { 300 } else { 3000 };
    let dir = std::env::temp_dir().join(format!("ngdf-bench-levelset-{}", std::process::id()));
    let model = common::seeded_field_model(&dir);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let cloud: Vec<Point3<f64>> = (0..1500)
        .map(|_| ngdf::geometry::random::uniform_in_ball(&mut rng, &Point3::origin(), 0.05))
        .collect();
    let field = model.for_cloud(&cloud).expect("field");
    let queries: Vec<_> = (0..50).map(|_| uniform_pose_in_ball(&mut rng, &Point3::origin(), 0.5)).collect();
    let opts = LevelSetOptions { steps, record_every: 0, ..Default::default() };
    println!("| network | field | queries | steps | seconds | steps/s |");
    println!("|---|---|---|---|---|---|");
    let mut ends = Vec::new();
    for (name, f) in [("evaluator", &field as &dyn PoseField), ("candle (reference)", &Reference(&field))] {
        let start = Instant::now();
        let out = optimise_poses(f, &queries, &opts).expect("optimise");
        let secs = start.elapsed().as_secs_f64();
        println!("| 8 x 512 | {name} | 50 | {steps} | {secs:.1} | {:.0} |", steps as f64 / secs);
        ends.push(out.iter().map(|p| p.final_distance).sum::<f64>() / out.len() as f64);
    }
    println!("\nmean final predicted distance: evaluator {:.6} m, reference {:.6} m", ends[0], ends[1]);
    let _ = std::fs::remove_dir_all(&dir);
}
