//! The README's library example: a trained shape-conditioned field plans a reach and grasp for
//! the Panda from a point cloud alone.
//!
//! `cargo run --release --example plan_from_cloud -- OBJECT MODEL` with an asset folder
//! (`ngdf object make` or `ngdf object import`) and a field trained with an encoder
//! (`ngdf model train --encoder ...`). The object only stands in for your cameras: it is placed
//! in front of the robot and seen by the four-camera rig through the time-of-flight noise model.
//! The field and the planner get that cloud and nothing else.

ngdf::use_mimalloc!();

use nalgebra::{Point3, Vector3};
use ngdf::eval::reach::{ReachOptions, ReachWorld, Sensing};
use ngdf::geometry::Pose;
use ngdf::io::Artifact;
use ngdf::model::FieldModel;
use ngdf::objects::{asset::ObjectAsset, sdf_grid::SdfGrid};
use ngdf::plan::{ObjectSdf, PlannerOptions, PlanningScene, plan_with_field};
use ngdf::robot::panda::{PLANNING_START_Q, Panda};

fn main() -> anyhow::Result<()> {
    ngdf::model::flush_subnormals();
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(args.len() == 3, "usage: plan_from_cloud OBJECT MODEL");

    // Your cameras' cloud, in the robot's base frame (metres); here a simulated one.
    let asset = ObjectAsset::load(&args[1])?;
    let cameras = ReachWorld::new(&asset, ReachOptions::default())?;
    let cloud: Vec<Point3<f64>> = cameras.cloud(&cameras.object_pose(0)?, Sensing::Noisy, 0)?;

    // From here on, the cloud alone: the field's latent and the collision grid come from it.
    let model = FieldModel::load(&args[2])?;
    let field = model.for_cloud(&cloud)?;
    let grid = SdfGrid::from_points(&cloud, 0.005, 0.2, 0.005)?;
    let chain = Panda::hand_chain()?;
    let spheres = ngdf::sim::arm::collision_spheres(&chain)?;
    let scene =
        PlanningScene { chain: &chain, spheres: &spheres, object: ObjectSdf::new(&grid, Pose::identity()) };
    let centre = Point3::from(cloud.iter().map(|p| p.coords).sum::<Vector3<f64>>() / cloud.len() as f64);
    let plan = plan_with_field(&scene, &field, &PLANNING_START_Q, &centre, &PlannerOptions::default())?;

    let hand = chain.tip_pose(plan.trajectory.last())?;
    println!(
        "planned in {:.2} s: the hand ends at {:.3?} m, {:.4} m from a grasp by the field",
        plan.time_s,
        hand.translation.vector.as_slice(),
        plan.final_grasp_distance
    );
    Ok(())
}
