//! Evaluation: the level-set optimiser on a field whose zero set is known.

use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
use ngdf::eval::{LevelSetOptions, optimise_poses};
use ngdf::geometry::Pose;
use ngdf::geometry::grasp::grasp_distance;
use ngdf::geometry::random::uniform_pose_in_ball;
use ngdf::geometry::{NearestGraspField, PoseField};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn level_set_optimiser_converges_to_the_grasps_of_an_analytic_field() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let grasps: Vec<Pose> =
        (0..3).map(|_| uniform_pose_in_ball(&mut rng, &Point3::new(0.5, 0.0, 0.5), 0.1)).collect();
    let field = NearestGraspField { grasps: grasps.clone() };
    // Queries 5 cm and 0.3 rad off a grasp each.
    let queries: Vec<Pose> = (0..12)
        .map(|i| {
            let g = grasps[i % 3];
            let axis = nalgebra::Unit::new_normalize(Vector3::new(
                rng.random(),
                rng.random(),
                rng.random::<f64>() + 0.1,
            ));
            let shift =
                Vector3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5)
                    .normalize()
                    * 0.05;
            Pose::from_parts(
                Translation3::from(g.translation.vector + shift),
                UnitQuaternion::from_axis_angle(&axis, 0.3) * g.rotation,
            )
        })
        .collect();
    let out = optimise_poses(
        &field,
        &queries,
        &LevelSetOptions { record_every: 100, ..LevelSetOptions::default() },
    )
    .unwrap();
    for (i, p) in out.iter().enumerate() {
        let to_own = grasp_distance(&p.end, &grasps[i % 3])
            .min(grasp_distance(&p.end, &ngdf::geometry::grasp::flip_about_approach(&grasps[i % 3])));
        assert!(to_own < 0.004, "query {i} ended {to_own} m from its grasp (field {})", p.final_distance);
        assert!((p.final_distance - to_own).abs() < 1e-9 || p.final_distance <= to_own);
        assert_eq!(p.path.len(), 31);
        // Each recorded pose carries the field's distance of it: the start's is the field at
        // the query, the last's the final distance.
        assert!(p.path.iter().all(|s| s.distance_m.is_finite()));
        assert_eq!(p.path.last().unwrap().distance_m, p.final_distance);
        let first =
            field.mean_distance_and_gradient(&[ngdf::geometry::pose::to_raw(&queries[i])]).unwrap()[0].0;
        assert!((p.path[0].distance_m - first).abs() < 1e-9 && first > p.final_distance);
        assert!((p.end.rotation.norm() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn level_set_refuses_a_bad_learning_rate() {
    let field = NearestGraspField { grasps: vec![Pose::identity()] };
    let err =
        optimise_poses(&field, &[Pose::identity()], &LevelSetOptions { lr: -1.0, ..Default::default() })
            .unwrap_err();
    assert!(err.to_string().contains("learning rate"), "{err}");
}
