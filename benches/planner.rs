//! The planner's cost per iteration, term by term, and per plan (500 iterations of CHOMP-Adam),
//! on one core: the 8 x 512 field with seeded weights (the speed does not depend on them) as the
//! goal, a 6 x 12 cm cylinder at (0.5, 0, 0.5) as the obstacle, the Panda's collision spheres.
//! Prints a table.
//!
//! Then whole plans of K seeds in lockstep (`PlannerOptions::seeds`) on Table II's 4 x 256 field and
//! the 8 x 512, on one thread and on all.
//!
//! `RAYON_NUM_THREADS=1 cargo bench --bench planner` (NGDF_BENCH_QUICK=1: fewer repeats).

ngdf::use_mimalloc!();

use std::time::Instant;

#[path = "common/mod.rs"]
mod common;

use nalgebra::Point3;
use ngdf::geometry::Pose;
use ngdf::geometry::PoseField;
use ngdf::kinematics::JointAxis;
use ngdf::model::infer::fast::FastField;
use ngdf::model::infer::field::Field;
use ngdf::objects::asset::{ObjectAsset, ObjectSource};
use ngdf::objects::mesh::TriMesh;
use ngdf::objects::sdf_grid::{SdfGrid, SdfGridOptions};
use ngdf::plan::goal::field_goal;
use ngdf::plan::limits::{JointLimits, limit_pass};
use ngdf::plan::obstacle::{ObstacleWorkspace, obstacle_gradient};
use ngdf::plan::smooth::Smoothness;
use ngdf::plan::{ObjectSdf, PlannerOptions, PlanningScene, Trajectory, plan_with_field};
use ngdf::robot::Panda;
use ngdf::robot::panda::PLANNING_START_Q;

/// The field with its single poses on f16 weights.
struct Half<'a> {
    field: &'a Field<'a>,
    fast: FastField,
}

impl PoseField for Half<'_> {
    fn mean_distance_and_gradient(&self, poses: &[[f64; 7]]) -> ngdf::Result<Vec<(f64, [f64; 7])>> {
        let out = self.field.evaluate_raw_on(&self.fast, poses)?;
        Ok(out.distances.iter().zip(out.gradients).map(|(d, g)| (d.iter().sum::<f64>() / 5.0, g)).collect())
    }
}

/// Median seconds of `f` over `n` runs.
fn median(n: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..n)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[n / 2]
}

fn main() {
    ngdf::model::flush_subnormals();
    let quick = std::env::var_os("NGDF_BENCH_QUICK").is_some();
    let (reps, plans) = if quick { (200, 5) } else { (2000, 21) };
    let dir = std::env::temp_dir().join(format!("ngdf-bench-planner-{}", std::process::id()));
    let model = common::seeded_field_model(&dir);
    let cloud: Vec<Point3<f64>> = (0..1500)
        .map(|i| {
            let a = i as f64 * 0.7;
            Point3::new(0.5 + 0.03 * a.cos(), 0.03 * a.sin(), 0.44 + 0.12 * (i as f64 / 1500.0))
        })
        .collect();
    let field = model.for_cloud(&cloud).expect("field");
    let half = Half { field: &field, fast: field.evaluator_with_half_weights().expect("f16") };
    let asset = ObjectAsset::build(
        "cylinder",
        ObjectSource::Primitive { shape: "cylinder r 3 cm h 12 cm".into() },
        TriMesh::cylinder(0.03, 0.12, 32),
        Default::default(),
    )
    .expect("asset");
    let grid = SdfGrid::from_mesh(&asset.mesh, &SdfGridOptions { cell_m: Some(0.005), padding_m: Some(0.2) })
        .expect("grid");
    let chain = Panda::hand_chain().expect("chain");
    let spheres = ngdf::sim::arm::collision_spheres(&chain).expect("spheres");
    let scene = PlanningScene {
        chain: &chain,
        spheres: &spheres,
        object: ObjectSdf::new(&grid, Pose::translation(0.5, 0.0, 0.44)),
    };
    let cfg = PlannerOptions::default();
    let soft = chain.with_limits_shrunk(0.2).expect("soft");
    let (traj, _) =
        ngdf::plan::chomp::initial_trajectory(&soft, &PLANNING_START_Q, &Point3::new(0.5, 0.0, 0.5), &cfg)
            .expect("init");
    let n = traj.waypoints.len();
    let hand = chain.n_frames() - 1;

    // The terms, on the initial trajectory.
    let mut frames = vec![vec![Pose::identity(); chain.n_frames()]; n + 2];
    chain.fk_into(&traj.start, &mut frames[0]);
    chain.fk_into(&traj.anchor, &mut frames[n + 1]);
    let mut axes = vec![[JointAxis::default(); 7]; n];
    let fk = median(reps, || {
        for (i, q) in traj.waypoints.iter().enumerate() {
            chain.fk_into(q, &mut frames[i + 1]);
            chain.joint_axes_into(&frames[i + 1], &mut axes[i]);
        }
    });
    let mut ws = ObstacleWorkspace::default();
    let mut g = vec![[0.0; 7]; n];
    let obstacle = median(reps, || {
        obstacle_gradient(&spheres, &scene.object, &frames, &axes, 0.1, &cfg.obstacle, 0, &mut ws, &mut g);
    });
    let goal_f32 = median(reps, || {
        field_goal(&field, &frames[n][hand], hand, &axes[n - 1]).expect("goal");
    });
    let goal_f16 = median(reps, || {
        field_goal(&half, &frames[n][hand], hand, &axes[n - 1]).expect("goal");
    });
    let smooth = Smoothness::new(n, 0.1).expect("smooth");
    let limits = JointLimits::of(&soft).expect("limits");
    let mut u = vec![[0.0; 7]; n];
    let mut xi = traj.waypoints.clone();
    let mut scratch = (Vec::new(), Vec::new());
    let rest = median(reps, || {
        smooth.gradient_into(&Trajectory { waypoints: xi.clone(), ..traj.clone() }, &mut g);
        smooth.apply_a_inv(&g, &mut u);
        limit_pass(&mut xi, &limits, &smooth, 10, 1e-2, &mut scratch);
    });
    let plan_f32 = median(plans, || {
        plan_with_field(&scene, &field, &PLANNING_START_Q, &Point3::new(0.5, 0.0, 0.5), &cfg).expect("plan");
    });
    let plan_f16 = median(plans, || {
        plan_with_field(&scene, &half, &PLANNING_START_Q, &Point3::new(0.5, 0.0, 0.5), &cfg).expect("plan");
    });
    println!("machine: {}; one thread; {} collision spheres", ngdf::io::cpu_model(), spheres.len());
    println!("\n| term (8 x 512 field) | us per iteration |\n|---|---|");
    for (name, t) in [
        ("FK and joint axes of 30 waypoints", fk),
        ("obstacle: spheres against the grid, functional gradient", obstacle),
        ("goal: the field at the last hand pose and its joint gradient, f32 weights", goal_f32),
        ("goal: the same, f16 weights", goal_f16),
        ("smoothness gradient, A^-1, the limit pass", rest),
    ] {
        println!("| {name} | {:.1} |", t * 1e6);
    }
    println!("\n| plan (500 iterations, CHOMP-Adam), 8 x 512 | median ms |\n|---|---|");
    println!("| f32 field | {:.1} |", plan_f32 * 1e3);
    println!("| f16 field | {:.1} |", plan_f16 * 1e3);
    let _ = std::fs::remove_dir_all(&dir);

    // Seeds in lockstep (`PlannerOptions::seeds`) on both networks, on one thread and on all.
    let all = candle_core::utils::get_num_threads().max(2);
    println!(
        "\n| field | seeds | one thread: median ms | x one seed | {all} threads: median ms | x one seed | seeds kept of those asked |\n|---|---|---|---|---|---|---|"
    );
    let tii = ngdf::model::net::ngdf::NgdfConfig { layers: 4, hidden: 256, ..Default::default() };
    for (name, config) in [("4 x 256", tii), ("8 x 512", Default::default())] {
        let model = common::seeded_model_of(&dir, config);
        let field = model.for_cloud(&cloud).expect("field");
        let (mut one_1, mut one_n) = (0.0, 0.0);
        for seeds in [1, 4, 8, 16] {
            let cfg = PlannerOptions { seeds, ..cfg };
            let mut ran = 0;
            let mut timed = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
                pool.install(|| {
                    median(plans.min(if seeds > 4 { 5 } else { plans }), || {
                        let p = plan_with_field(
                            &scene,
                            &field,
                            &PLANNING_START_Q,
                            &Point3::new(0.5, 0.0, 0.5),
                            &cfg,
                        )
                        .expect("plan");
                        ran = p.seed_ends.len().max(1);
                    })
                })
            };
            let (t1, tn) = (timed(1), timed(all));
            if seeds == 1 {
                (one_1, one_n) = (t1, tn);
            }
            println!(
                "| {name} | {seeds} | {:.1} | {:.2} | {:.1} | {:.2} | {ran} of {seeds} |",
                t1 * 1e3,
                t1 / one_1,
                tn * 1e3,
                tn / one_n
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
