//! Diagnostic: where the pads meet the true mesh and the segmented cloud.

ngdf::use_mimalloc!();

use nalgebra::{Point3, Vector3};
use ngdf::eval::reach::{FieldView, Method, Sensing};
use ngdf::eval::realworld::{RealWorldOptions, TableWorld};
use ngdf::grasps::hand::{between_pads, OPEN_HAND};
use ngdf::io::Artifact;
use ngdf::model::FieldModel;
use ngdf::objects::asset::ObjectAsset;
use ngdf::objects::mesh::SurfaceSampler;
use ngdf::sim::table::StableClass;
use rand::SeedableRng;

fn contacts(local: &[(Point3<f64>, Vector3<f64>)]) -> String {
    let inside: Vec<_> = local.iter().filter(|(p, _)| between_pads(p)).collect();
    if inside.is_empty() {
        return "0 | - | - | - | -".into();
    }
    let ymax = inside.iter().map(|(p, _)| p.y).fold(f64::MIN, f64::max);
    let ymin = inside.iter().map(|(p, _)| p.y).fold(f64::MAX, f64::min);
    let ang = |side: f64, y: f64| {
        let ns: Vector3<f64> = inside.iter().filter(|(p, _)| (p.y - y).abs() < 0.002).map(|(_, n)| *n).sum();
        if ns.norm() == 0.0 {
            return f64::NAN;
        }
        (ns.normalize().dot(&Vector3::new(0.0, side, 0.0))).clamp(-1.0, 1.0).acos().to_degrees()
    };
    let zs: Vec<f64> = inside.iter().map(|(p, _)| p.z - OPEN_HAND[2].centre_m[2]).collect();
    let zmean = zs.iter().sum::<f64>() / zs.len() as f64;
    format!(
        "{} | {:.1} | {:.1} | {:.0}/{:.0} | {:.1}",
        inside.len(),
        1e3 * (ymax - ymin),
        1e3 * 0.5 * (ymax + ymin),
        ang(1.0, ymax),
        ang(-1.0, ymin),
        1e3 * zmean
    )
}

fn main() -> anyhow::Result<()> {
    ngdf::model::flush_subnormals();
    let args: Vec<String> = std::env::args().collect();
    let asset = ObjectAsset::load(&args[1])?;
    let model = FieldModel::load(&args[2])?;
    let trials: usize = args[3].parse()?;
    let sensing = if args[4] == "noisy" { Sensing::Noisy } else { Sensing::Clean };
    let classes: &[StableClass] = if args[5] == "upright" {
        &[StableClass::Upright]
    } else {
        &[StableClass::Upright, StableClass::Sideways, StableClass::UpsideDown]
    };
    let margin: f64 = args.get(6).map_or(Ok(0.004), |s| s.parse())?;
    let mut options = RealWorldOptions::default();
    options.reach.planner.seeds = 16;
    options.reach.centre.candidates = 16;
    options.reach.centre.margin_m = margin;
    options.reach.centre.contact_cone_deg = args.get(7).map(|s| s.parse()).transpose()?;
    let table = TableWorld::new(&asset, options)?.with_classes(classes);
    let view = FieldView::Cloud(&model);
    let sampler = SurfaceSampler::new(&asset.mesh)?;
    let normals = asset.mesh.triangle_normals();
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let surface: Vec<(Point3<f64>, Vector3<f64>)> = (0..100_000)
        .map(|_| {
            let (p, t) = sampler.sample(&mut rng);
            (p, normals[t])
        })
        .collect();
    println!("| trial | stage | fingers mm | rise mm | mesh between | mesh width mm | mesh centre y mm | normal angles L/R deg | mesh z off pad mm | cloud between | cloud width | cloud centre y | - | cloud z |");
    for k in 0..trials {
        let group = table.trial_group("", &[(Method::NgdfCentred, Some(&view))], &[], sensing, 0, k)?;
        let (Some(stable), Some(sensed)) = (&group.stable, &group.sensed) else { continue };
        let (trial, plan) = &group.trials[0];
        let Some(plan) = plan else {
            println!("| {k} | {} (no plan) |", trial.failure_stage);
            continue;
        };
        let hand = ngdf::geometry::pose::from_raw(&plan.final_hand_pose)?;
        let to_hand = hand.inverse() * stable.pose;
        let mesh_local: Vec<_> =
            surface.iter().map(|(p, n)| (to_hand * p, to_hand.rotation * n)).collect();
        let seen: &[Point3<f64>] = sensed.segmentation.as_ref().map_or(&[], |s| s.object.as_slice());
        let cloud_local: Vec<_> =
            seen.iter().map(|p| (hand.inverse_transform_point(p), Vector3::zeros())).collect();
        let ex = trial.reach.as_ref().map(|r| r.execution.clone());
        let (f, rise) = ex.flatten().map_or((f64::NAN, f64::NAN), |e| (e.final_fingers_m[0] + e.final_fingers_m[1], e.object_rise_m));
        println!(
            "| {k} | {} | {:.1} | {:.0} | {} | {} |",
            if trial.failure_stage.is_empty() { "ok" } else { &trial.failure_stage },
            1e3 * f,
            1e3 * rise,
            contacts(&mesh_local),
            contacts(&cloud_local)
        );
    }
    Ok(())
}
