//! Grasp data: shaking trials per second on one core, per object and per trial setting (the
//! first release's and today's default, with the share of positives each finds), and labels
//! per second for 1M queries against 4000 grasps (2000 positives and their flips), k-d tree
//! against the blocked brute force. Prints tables.
//!
//! `cargo bench --bench grasp_data` (NGDF_BENCH_QUICK=1 for a short run).

ngdf::use_mimalloc!();

use std::time::Instant;

use ngdf::dataset::{GraspSet, Search};
use ngdf::geometry::random::uniform_pose_in_ball;
use ngdf::grasps::{CandidateOptions, ShakeOptions, ShakeScene, sample_candidates};
use ngdf::objects::asset::{ObjectAsset, ObjectSource};
use ngdf::objects::mjcf::ObjectPhysics;
use ngdf::objects::{DEFAULT_CELL_M, Family, TriMesh};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// (trials/s, steps/s, convex parts, share of positives).
fn trials_per_second(asset: &ObjectAsset, n: usize, params: ShakeOptions) -> (f64, f64, usize, f64) {
    let candidates =
        sample_candidates(asset, &CandidateOptions { count: n, ..CandidateOptions::default() }, 0)
            .expect("candidates");
    let scene = ShakeScene::new(asset, params).expect("scene");
    let mut data = scene.make_data();
    let start = Instant::now();
    let mut steps = 0;
    let mut held = 0;
    for c in &candidates {
        let outcome = scene.run(&mut data, &c.pose).expect("trial");
        steps += outcome.steps;
        held += outcome.success as usize;
    }
    let secs = start.elapsed().as_secs_f64();
    (n as f64 / secs, steps as f64 / secs, asset.parts.len(), held as f64 / n as f64)
}

/// A family mug written to STL in millimetres, off-centre, with a sliver glued on (a face and
/// its reverse on a surface edge), imported as a user's file would be.
fn imported_mug() -> ObjectAsset {
    let mut mesh = ngdf::objects::make_mesh(&Family::Mug.sample(3), DEFAULT_CELL_M).expect("mesh");
    let [a, b, _] = mesh.triangles[0];
    mesh.vertices.push(nalgebra::Point3::new(0.0, 0.0, 0.4));
    let x = (mesh.vertices.len() - 1) as u32;
    mesh.triangles.extend([[a, b, x], [a, x, b]]);
    for v in &mut mesh.vertices {
        *v = nalgebra::Point3::from((v.coords + nalgebra::Vector3::new(0.03, 0.01, 0.0)) * 1000.0);
    }
    let path = std::env::temp_dir().join(format!("ngdf-bench-mug-{}.stl", std::process::id()));
    std::fs::write(&path, ngdf::objects::import::to_stl(&mesh).expect("stl")).expect("write");
    let options = ngdf::objects::import::ImportOptions { scale: 0.001, ..Default::default() };
    let asset =
        ObjectAsset::from_file("imported_mug_3", &path, options, ObjectPhysics::default()).expect("import");
    let _ = std::fs::remove_file(&path);
    asset
}

fn main() {
    let quick = std::env::var_os("NGDF_BENCH_QUICK").is_some();
    let n_trials = if quick { 32 } else { 200 };
    println!("shaking trials, one thread, {n_trials} sampled candidates each");
    println!("| object | convex parts | trial | trials/s | steps/s | positives |");
    println!("|---|---|---|---|---|---|");
    let cylinder = ObjectAsset::build(
        "cylinder",
        ObjectSource::Primitive { shape: "cylinder r=0.025 h=0.12".into() },
        TriMesh::cylinder(0.025, 0.12, 48),
        ObjectPhysics::default(),
    )
    .expect("cylinder");
    let mut objects = vec![cylinder];
    for family in [Family::Bottle, Family::Bowl, Family::Mug] {
        objects.push(
            ObjectAsset::from_family(&format!("{family}_0"), family.sample(0), 0, DEFAULT_CELL_M)
                .expect("object"),
        );
    }
    objects.push(imported_mug());
    let trials = [("first release", ShakeOptions::first_release()), ("default", ShakeOptions::default())];
    for asset in objects.iter().filter(|_| std::env::var_os("NGDF_BENCH_LABELS_ONLY").is_none()) {
        for (name, params) in trials {
            let (tps, sps, parts, positives) = trials_per_second(asset, n_trials, params);
            println!("| {} | {parts} | {name} | {tps:.1} | {sps:.0} | {positives:.2} |", asset.manifest.name);
        }
    }

    // Two grasp sets of 2000 (4000 with their flips): antipodal grasps on the mug, as real
    // positives lie, and the harder case of poses spread uniformly in a 10 cm ball.
    let mug = &objects[3];
    let centre = mug.mesh.volume_centroid().expect("volume");
    let antipodal = CandidateOptions {
        count: 2000,
        perturbed_share: 0.0,
        random_share: 0.0,
        ..CandidateOptions::default()
    };
    let on_mug: Vec<_> =
        sample_candidates(mug, &antipodal, 1).expect("grasps").iter().map(|c| c.pose).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let spread: Vec<_> = (0..2000).map(|_| uniform_pose_in_ball(&mut rng, &centre, 0.1)).collect();
    let n_queries = if quick { 100_000 } else { 1_000_000 };
    let queries: Vec<_> = (0..n_queries).map(|_| uniform_pose_in_ball(&mut rng, &centre, 0.5)).collect();
    println!("\nlabels of queries uniform within 0.5 m, {} threads", rayon::current_num_threads());
    println!("| grasps | search | queries | seconds | labels/s |");
    println!("|---|---|---|---|---|");
    for (name, positives) in [("mug antipodal", &on_mug), ("10 cm ball", &spread)] {
        let set = GraspSet::new(positives).expect("grasp set");
        for (search, n) in [(Search::Tree, n_queries), (Search::BruteForce, n_queries / 10)] {
            let start = Instant::now();
            let labels = set.label_all(&queries[..n], search);
            let secs = start.elapsed().as_secs_f64();
            std::hint::black_box(labels);
            println!("| {name}, {} | {search:?} | {n} | {secs:.2} | {:.0} |", set.len(), n as f64 / secs);
        }
    }
}
