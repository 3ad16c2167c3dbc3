//! Where a shape-conditioned field fails on the table: the real-system protocol's trial, and the
//! same object floating (Table II's scene) at the table's pose, upright at Table II's centre, at
//! Table II's orientation, turned 90 deg about x, and with the upright cloud turned 90 deg with
//! its object (an equivariant field fails there as it fails upright: the cloud, not the pose, is
//! what it has not seen). Noise-free cameras; every object upright on the table.
//!
//! `cargo run --release --example field_orientation -- OBJECT MODEL TRIALS` (an asset folder and a
//! field trained with an encoder, e.g. `runs/cache/objects/bottle_0_*` and
//! `runs/cache/models/shape_bottle_0_*` after the realworld program). Prints, per scene, the
//! trials, the clean successes, the field grasps that hold in the labelling trial and those whose
//! open hand starts inside the object. docs/realworld.md ("The fields") quotes its output.

ngdf::use_mimalloc!();

use std::collections::BTreeMap;
use std::f64::consts::FRAC_PI_2;

use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
use ngdf::eval::reach::{FieldView, Method, ReachOptions, ReachTrial, ReachWorld, Sensing, placed};
use ngdf::eval::realworld::{RealWorldOptions, TableWorld};
use ngdf::geometry::Pose;
use ngdf::io::Artifact;
use ngdf::model::FieldModel;
use ngdf::objects::asset::ObjectAsset;
use ngdf::sim::table::StableClass;

fn main() -> anyhow::Result<()> {
    ngdf::model::flush_subnormals();
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(args.len() == 4, "usage: field_orientation OBJECT MODEL TRIALS");
    let asset = ObjectAsset::load(&args[1])?;
    let model = FieldModel::load(&args[2])?;
    let trials: usize = args[3].parse()?;
    anyhow::ensure!((1..=1000).contains(&trials), "TRIALS {trials} is not in 1..=1000");
    let view = FieldView::Cloud(&model);
    let table = TableWorld::new(&asset, RealWorldOptions::default())?.with_classes(&[StableClass::Upright]);
    // The floating scene's cameras aim where the table's do.
    let target = Point3::new(0.525, 0.0, 0.485);
    let float =
        ReachWorld::new(&asset, ReachOptions { centre_m: target.coords.into(), ..Default::default() })?;
    let mut tally = BTreeMap::<&str, [usize; 4]>::new();
    let mut add = |name, t: &ReachTrial| {
        let e = tally.entry(name).or_default();
        e[0] += 1;
        e[1] += (t.held && !t.hand_overlaps) as usize;
        e[2] += t.final_pose_holds as usize;
        e[3] += t.hand_overlaps as usize;
    };
    let turn_x = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2);
    for k in 0..trials {
        let stable =
            table.stable_pose(0, k)?.map_err(|e| anyhow::anyhow!("trial {k}: no stable pose: {e:?}"))?;
        let group = table.trial_group("", &[(Method::Ngdf, Some(&view))], &[], Sensing::Clean, 0, k)?;
        let on_table =
            group.trials[0].0.reach.clone().ok_or_else(|| anyhow::anyhow!("trial {k}: no plan"))?;
        add("A on the table", &on_table);
        let upright = stable.pose;
        let scenes = [
            ("B floating at the table's pose", upright),
            (
                "C floating upright at Table II's centre",
                placed(&asset, &upright.rotation, &Point3::new(0.5, 0.0, 0.5)),
            ),
            ("D floating at Table II's orientation", float.object_pose(k % 30)?),
            ("E floating turned 90 deg about x", placed(&asset, &(turn_x * upright.rotation), &target)),
        ];
        for (name, pose) in scenes {
            let cloud = float.cloud(&pose, Sensing::Clean, k)?;
            let plan = float.plan_field_in(&view, Method::Ngdf, &float.scene(&pose), &pose, &cloud)?;
            add(name, &float.measure(Method::Ngdf, k, Some(&plan), &pose, plan.time_s)?);
        }
        // F: B's upright cloud turned 90 deg about x with its object, about the cloud's mean.
        let cloud = float.cloud(&upright, Sensing::Clean, k)?;
        let mean = cloud.iter().map(|p| p.coords).sum::<Vector3<f64>>() / cloud.len() as f64;
        let turn = Pose::from_parts(Translation3::from(mean), turn_x)
            * Pose::from_parts(Translation3::from(-mean), UnitQuaternion::identity());
        let turned: Vec<Point3<f64>> = cloud.iter().map(|p| turn * p).collect();
        let pose = turn * upright;
        let plan = float.plan_field_in(&view, Method::Ngdf, &float.scene(&pose), &pose, &turned)?;
        add(
            "F the upright cloud turned with its object",
            &float.measure(Method::Ngdf, k, Some(&plan), &pose, plan.time_s)?,
        );
    }
    println!("scene: trials, clean, field grasp holds, hand starts inside");
    for (scene, [n, clean, holds, inside]) in tally {
        println!("{scene}: {n}, {clean}, {holds}, {inside}");
    }
    Ok(())
}
