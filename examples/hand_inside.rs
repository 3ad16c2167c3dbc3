//! Where the open hand starts inside the object on the real-system protocol's table, and
//! whether the cameras saw that part of the object: the centred field grasp (`ngdf_centred`, 16
//! planner seeds, every seed's grasp tried, as `realworld_best.toml` runs it) on the development
//! split's trials, and for every trial scored "hand inside", the hand's boxes that cut the mesh,
//! how deep, how high above the table, and how far the nearest segmented point is from the
//! deepest cut.
//!
//! With every trial it also counts the open hand's samples (3 mm apart) that no camera saw
//! through ([`ngdf::perception::FreeSpace`], within the segmented cloud's bounds), how far the
//! farthest is from a segmented point, and how many of them 1, 2, 3 and 4 cameras saw behind a
//! surface: whether what the cameras saw could have told a hand inside from a clean one.
//!
//! `cargo run --release --example hand_inside -- OBJECT MODEL TRIALS SENSING CLASSES [MARGIN [CONE
//! [TURN]]]` (an asset folder such as `runs/cache/realworld/objects/024_bowl_*`, a field trained
//! with an encoder such as `runs/cache/models/shape_bowls_mixed_*`, trials, `noisy` or `clean`,
//! `upright` or `all` stable poses, and the centring's margin in metres, `contact_cone_deg` and
//! `turn_step_deg` (`-`: not set), as `realworld_best.toml` if left out). docs/realworld.md
//! ("Where the hand is inside", "What the cameras saw behind the surface") quotes its output.

ngdf::use_mimalloc!();

mod common;

use nalgebra::Point3;
use ngdf::eval::reach::{FieldView, Method};
use ngdf::eval::realworld::TableWorld;
use ngdf::grasps::hand::OPEN_HAND;
use parry3d::query::PointQuery;

fn main() -> anyhow::Result<()> {
    ngdf::model::flush_subnormals();
    let (common::TableArgs { asset, model, trials, sensing, classes }, rest) =
        common::table_args("hand_inside OBJECT MODEL TRIALS SENSING CLASSES [MARGIN [CONE [TURN]]]", 0..=3)?;
    let mut options = common::sixteen_seeds();
    if let Some(m) = rest.first() {
        options.reach.centre.margin_m = m.parse()?;
    }
    // "-": not set.
    let optional = |i: usize| -> anyhow::Result<Option<f64>> {
        Ok(rest.get(i).filter(|s| s.as_str() != "-").map(|s| s.parse()).transpose()?)
    };
    options.reach.centre.contact_cone_deg = optional(1)?;
    options.reach.centre.turn_step_deg = optional(2)?;
    let rig = ngdf::perception::camera::planning_rig(&Point3::from(options.rig_target_m))?;
    let tolerance = options.free_space_tolerance_m;
    let top_z = options.table.top_z_m;
    let table = TableWorld::new(&asset, options)?.with_classes(classes);
    let view = FieldView::Cloud(&model);
    let mesh = asset.mesh.to_parry_with(parry3d::shape::TriMeshFlags::ORIENTED)?;
    // The open hand's samples 3 mm apart (hand frame).
    let samples: Vec<Point3<f64>> = OPEN_HAND.iter().flat_map(|b| box_samples(b, 0.003)).collect();
    let mut hidden_clean = Vec::new();
    println!(
        "| trial | hidden samples of the open hand (the farthest from a segmented point, mm) | boxes inside the mesh | deepest (mm) | its height above the table (mm) | nearest segmented point to it (mm) | lowest segmented point above the table (mm) |"
    );
    println!("|---|---|---|---|---|---|---|");
    let (mut inside, mut clean) = (0, 0);
    for k in 0..trials {
        let group = table.trial_group("", &[(Method::NgdfCentred, Some(&view))], &[], sensing, 0, k)?;
        let (Some(stable), Some(sensed)) = (&group.stable, &group.sensed) else { continue };
        let (trial, plan) = &group.trials[0];
        clean += trial.clean_success as usize;
        let Some(plan) = plan else { continue };
        let hand = ngdf::geometry::pose::from_raw(&plan.final_hand_pose)?;
        // The open hand's samples no camera saw through, within the segmented cloud's bounds.
        let hidden = match &sensed.segmentation {
            Ok(s) => {
                let free = ngdf::perception::FreeSpace::new(&rig, &sensed.views, tolerance)?;
                let (lo, hi) = ngdf::geometry::grid::bounds_of(&s.object).expect("a segmented object");
                let tree = ngdf::geometry::normals::cloud_tree(&s.object);
                let hidden: Vec<(f64, usize)> = samples
                    .iter()
                    .map(|l| hand * l)
                    .filter(|p| ngdf::geometry::grid::within(p, &lo, &hi) && !free.seen_free(p))
                    .map(|p| {
                        let key = ngdf::geometry::normals::key(&p);
                        (
                            tree.nearest_one::<kiddo::SquaredEuclidean>(&key).distance.sqrt(),
                            free.behind_count(&p),
                        )
                    })
                    .collect();
                let by = |n: usize| hidden.iter().filter(|h| h.1 >= n).count();
                (
                    hidden.len(),
                    1e3 * hidden.iter().fold(0.0, |a: f64, b| a.max(b.0)),
                    [by(1), by(2), by(3), by(4)],
                )
            }
            Err(_) => (0, 0.0, [0; 4]),
        };
        let shown = format!("{} ({:.1}) {:?}", hidden.0, hidden.1, hidden.2);
        if trial.clean_success {
            hidden_clean.push(hidden);
        }
        if trial.failure_stage != "hand_inside" {
            continue;
        }
        inside += 1;
        let to_object = stable.pose.inverse() * hand;
        // Samples 1 mm apart through each box, in the object's frame: those inside the mesh.
        // The deepest sample inside the mesh (depth, world point); none: the hand meets only
        // the convex parts, within their fit of the mesh.
        let (mut names, mut deepest) = (Vec::new(), None::<(f64, Point3<f64>)>);
        for b in &OPEN_HAND {
            let mut any = false;
            for local in box_samples(b, 0.001) {
                let p = to_object * local;
                let q = ngdf::objects::mesh::parry_vector(&p);
                let proj = mesh.project_local_point(q, false);
                if proj.is_inside {
                    any = true;
                    let depth = (proj.point - q).length() as f64;
                    if deepest.is_none_or(|(d, _)| depth > d) {
                        deepest = Some((depth, hand * local));
                    }
                }
            }
            if any {
                names.push(b.geom);
            }
        }
        let seen: &[Point3<f64>] = sensed.segmentation.as_ref().map_or(&[], |s| s.object.as_slice());
        let lowest = seen.iter().map(|s| s.z).fold(f64::INFINITY, f64::min);
        let cut = match deepest {
            Some((depth, at)) => {
                let nearest = seen.iter().map(|s| (s - at).norm()).fold(f64::INFINITY, f64::min);
                format!("{:.1} | {:.1} | {:.1}", 1e3 * depth, 1e3 * (at.z - top_z), 1e3 * nearest)
            }
            None => "- | - | -".to_string(),
        };
        println!("| {k} | {shown} | {} | {cut} | {:.1} |", names.join(", "), 1e3 * (lowest - top_z));
    }
    println!(
        "\n{} of {trials} trials clean, {inside} with the open hand inside ({})",
        clean, asset.manifest.name
    );
    hidden_clean.sort_by_key(|h| h.0);
    let listed: Vec<String> =
        hidden_clean.iter().map(|(n, far, by)| format!("{n} ({far:.1}) {by:?}")).collect();
    println!(
        "hidden samples of the open hand in the clean trials (of {}; the farthest from a segmented point, mm): {}",
        samples.len(),
        listed.join(", ")
    );
    Ok(())
}

/// Points `step_m` apart (or a little closer) through box `b`, its faces included (hand frame).
fn box_samples(b: &ngdf::grasps::hand::HandBox, step_m: f64) -> Vec<Point3<f64>> {
    let n = |k: usize| ((2.0 * b.half_m[k] / step_m).ceil() as usize).max(1);
    let at = |k: usize, t: usize| b.centre_m[k] - b.half_m[k] + 2.0 * b.half_m[k] * t as f64 / n(k) as f64;
    let mut out = Vec::new();
    for i in 0..=n(0) {
        for j in 0..=n(1) {
            for l in 0..=n(2) {
                out.push(Point3::new(at(0, i), at(1, j), at(2, l)));
            }
        }
    }
    out
}
