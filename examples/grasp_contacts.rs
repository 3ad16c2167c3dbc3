//! Where the closing pads meet the object on the real-system protocol's table: the centred field
//! grasp (`ngdf_centred`, 16 planner seeds, every seed's grasp tried, as `realworld_margin.toml`
//! and `realworld_contacts.toml` run it) on the development split's trials, and for each trial,
//! what lay between the pads of the open hand at the last waypoint, of the true mesh and of the
//! segmented cloud: how many points, how wide across the jaw, how far off the jaw's centre, how
//! far along the approach from the pads' centres, and (of the mesh) the angle between the closing
//! axis and the surface's normal where each pad meets it first. A jaw that meets a surface
//! steeper than its friction cone wedges the object out: "not held".
//!
//! `cargo run --release --example grasp_contacts -- OBJECT MODEL TRIALS SENSING CLASSES MARGIN [CONE]`
//! (an asset folder such as `runs/cache/realworld/objects/006_mustard_bottle_*`, a field trained
//! with an encoder such as `runs/cache/models/shape_bottles_mixed_*`, trials, `noisy` or `clean`,
//! `upright` or `all` stable poses, the centring's margin in metres, and its `contact_cone_deg`,
//! none if left out). docs/realworld.md ("Grasps that close and let go") quotes its output.

ngdf::use_mimalloc!();

mod common;

use nalgebra::{Point3, Vector3};
use ngdf::eval::reach::{FieldView, Method};
use ngdf::eval::realworld::TableWorld;
use ngdf::grasps::hand::{CONTACT_BAND_M, PAD_CENTRE_Z_M, between_pads};
use ngdf::objects::mesh::SurfaceSampler;
use rand::SeedableRng;

/// Points (hand frame) between the pads and, where known, their normals: count, width across
/// the jaw (mm), its centre (mm), the mean offset along the approach from the pads' centres
/// (mm), and the angle at each pad's first contact (deg; "-" without normals).
fn between(local: &[(Point3<f64>, Option<Vector3<f64>>)]) -> String {
    let inside: Vec<_> = local.iter().filter(|(p, _)| between_pads(p)).collect();
    if inside.is_empty() {
        return "0 | - | - | - | -".into();
    }
    let hi = inside.iter().map(|(p, _)| p.y).fold(f64::MIN, f64::max);
    let lo = inside.iter().map(|(p, _)| p.y).fold(f64::MAX, f64::min);
    let angle = |side: f64, edge: f64| -> Option<f64> {
        let mut sum = Vector3::zeros();
        for (_, n) in inside.iter().filter(|(p, _)| (p.y - edge).abs() <= CONTACT_BAND_M) {
            sum += (*n)? * side;
        }
        (sum.norm() > 0.0).then(|| (sum.y * side / sum.norm()).clamp(-1.0, 1.0).acos().to_degrees())
    };
    let angles = match (angle(1.0, hi), angle(-1.0, lo)) {
        (Some(l), Some(r)) => format!("{l:.0} / {r:.0}"),
        _ => "-".into(),
    };
    let along = inside.iter().map(|(p, _)| p.z - PAD_CENTRE_Z_M).sum::<f64>() / inside.len() as f64;
    format!(
        "{} | {:.1} | {:.1} | {:.1} | {angles}",
        inside.len(),
        1e3 * (hi - lo),
        1e3 * 0.5 * (hi + lo),
        1e3 * along
    )
}

fn main() -> anyhow::Result<()> {
    ngdf::model::flush_subnormals();
    let (common::TableArgs { asset, model, trials, sensing, classes }, rest) =
        common::table_args("grasp_contacts OBJECT MODEL TRIALS SENSING CLASSES MARGIN [CONE]", 1..=2)?;
    let mut options = common::sixteen_seeds();
    options.reach.centre.margin_m = rest[0].parse()?;
    options.reach.centre.contact_cone_deg = rest.get(1).map(|s| s.parse()).transpose()?;
    options.reach.centre.check()?;
    let table = TableWorld::new(&asset, options)?.with_classes(classes);
    let view = FieldView::Cloud(&model);
    // The true surface, 100k points with their triangles' normals (object frame).
    let sampler = SurfaceSampler::new(&asset.mesh)?;
    let normals = asset.mesh.triangle_normals();
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let surface: Vec<(Point3<f64>, Vector3<f64>)> = (0..100_000)
        .map(|_| {
            let (p, t) = sampler.sample(&mut rng);
            (p, normals[t])
        })
        .collect();
    println!(
        "| trial | outcome | fingers at the end (mm) | mesh between the pads | width | centre | along | angles L / R (deg) | cloud between the pads | width | centre | along | - |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for k in 0..trials {
        let group = table.trial_group("", &[(Method::NgdfCentred, Some(&view))], &[], sensing, 0, k)?;
        let (Some(stable), Some(sensed)) = (&group.stable, &group.sensed) else { continue };
        let (trial, plan) = &group.trials[0];
        let outcome = if trial.failure_stage.is_empty() { "clean" } else { trial.failure_stage.as_str() };
        let Some(plan) = plan else {
            println!("| {k} | {outcome} (no plan) |");
            continue;
        };
        let hand = ngdf::geometry::pose::from_raw(&plan.final_hand_pose)?;
        let to_hand = hand.inverse() * stable.pose;
        let mesh: Vec<_> = surface.iter().map(|(p, n)| (to_hand * p, Some(to_hand.rotation * n))).collect();
        let seen: &[Point3<f64>] = sensed.segmentation.as_ref().map_or(&[], |s| s.object.as_slice());
        let cloud: Vec<_> = seen.iter().map(|p| (hand.inverse_transform_point(p), None)).collect();
        let fingers =
            trial.reach.as_ref().and_then(|r| r.execution.as_ref()).map_or("-".into(), |e| {
                format!("{:.1}", 1e3 * (e.final_fingers_m[0] + e.final_fingers_m[1]))
            });
        println!("| {k} | {outcome} | {fingers} | {} | {} |", between(&mesh), between(&cloud));
    }
    Ok(())
}
