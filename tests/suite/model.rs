//! The field: encoder equivariance, the network learning, pose gradients, checkpoints, and
//! training that stops cleanly.

use candle_core::{Module, Tensor};
use candle_nn::{VarBuilder, VarMap};
use nalgebra::{Point3, Vector3};
use ngdf::dataset::{TrainingSet, TrainingSetOptions, ViewOptions};
use ngdf::geometry::Pose;
use ngdf::geometry::random::{uniform_pose_in_ball, uniform_rotation};
use ngdf::grasps::table::{GraspOrigin, GraspRecord, GraspTable};
use ngdf::grasps::{GraspSource, ShakeOptions};
use ngdf::io::Artifact;
use ngdf::model::infer::field::FieldModel;
use ngdf::model::net::encoder::{ConstantEncoder, ShapeEncoder, VnEncoder, VnEncoderConfig};
use ngdf::model::net::init::seeded_init;
use ngdf::model::net::ngdf::{NgdfConfig, NgdfNet};
use ngdf::model::optim::AdamOptions;
use ngdf::model::train::checkpoint::EncoderSpec;
use ngdf::model::train::config::TrainOptions;
use ngdf::model::train::data::{TrainObject, prepare_object};
use ngdf::model::train::trainer::Trainer;
use ngdf::objects::TriMesh;
use ngdf::objects::asset::{ObjectAsset, ObjectSource};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

fn small_encoder() -> VnEncoder {
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, candle_core::DType::F32, &candle_core::Device::Cpu);
    let enc = VnEncoder::new(VnEncoderConfig { k: 8, hidden: 16, latent: 12, blocks: 2 }, vb).unwrap();
    seeded_init(&varmap, "", 1).unwrap();
    enc
}

fn cloud(n: usize, seed: u64) -> Vec<[f32; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let p = ngdf::geometry::random::uniform_in_ball(&mut rng, &Point3::origin(), 0.1);
            // An anisotropic blob, so that no rotation maps it onto itself.
            [p.x as f32 * 1.5, p.y as f32, p.z as f32 * 0.6]
        })
        .collect()
}

#[test]
fn vn_encoder_is_rotation_equivariant_and_point_order_invariant() {
    let enc = small_encoder();
    let c = cloud(120, 2);
    let z = enc.encode(std::slice::from_ref(&c)).unwrap().squeeze(0).unwrap().to_vec2::<f32>().unwrap();
    let scale = z.iter().flatten().map(|v| v.abs()).fold(0.0f32, f32::max);
    assert!(scale > 1e-3, "latent is degenerate: {scale}");
    let r = uniform_rotation(&mut ChaCha8Rng::seed_from_u64(5));
    let turned: Vec<[f32; 3]> = c
        .iter()
        .map(|p| {
            let v = r * Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            [v.x as f32, v.y as f32, v.z as f32]
        })
        .collect();
    let zr = enc.encode(&[turned]).unwrap().squeeze(0).unwrap().to_vec2::<f32>().unwrap();
    let mut worst = 0.0f32;
    for (a, b) in z.iter().zip(&zr) {
        let expect = r * Vector3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        for k in 0..3 {
            worst = worst.max((expect[k] as f32 - b[k]).abs());
        }
    }
    assert!(worst < 1e-4 * scale.max(1.0), "rotated latent differs by {worst} (scale {scale})");
    let mut shuffled = c.clone();
    shuffled.shuffle(&mut ChaCha8Rng::seed_from_u64(9));
    let zs = enc.encode(&[shuffled]).unwrap().squeeze(0).unwrap().to_vec2::<f32>().unwrap();
    let diff = z.iter().flatten().zip(zs.iter().flatten()).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    assert!(diff < 1e-5 * scale.max(1.0), "shuffled latent differs by {diff}");
}

#[test]
fn ngdf_network_overfits_a_tiny_batch() {
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, candle_core::DType::F32, &candle_core::Device::Cpu);
    let net = NgdfNet::new(NgdfConfig { layers: 8, hidden: 64, latent_dim: 6, ..NgdfConfig::default() }, vb)
        .unwrap();
    seeded_init(&varmap, "", 3).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for _ in 0..32 {
        let q = uniform_pose_in_ball(&mut rng, &Point3::origin(), 0.3);
        let g = uniform_pose_in_ball(&mut rng, &Point3::origin(), 0.05);
        ngdf::model::train::data::input_row(
            ngdf::model::net::ngdf::PoseInput::Quaternion,
            &q,
            &[[0.1, 0.2, 0.3], [0.0, -0.1, 0.2]],
            &mut x,
        );
        y.extend(ngdf::geometry::grasp::control_point_distances(&q, &g).map(|v| v as f32));
    }
    let x = Tensor::from_vec(x, (32, 13), &candle_core::Device::Cpu).unwrap();
    let y = Tensor::from_vec(y, (32, 5), &candle_core::Device::Cpu).unwrap();
    let mut adam = ngdf::model::optim::Adam::new(
        ngdf::model::named_vars(&varmap),
        AdamOptions { lr: 1e-3, ..AdamOptions::default() },
    )
    .unwrap();
    let loss_of = |net: &NgdfNet| (net.forward(&x).unwrap() - &y).unwrap().abs().unwrap().mean_all().unwrap();
    let first = loss_of(&net).to_scalar::<f32>().unwrap();
    for _ in 0..400 {
        let loss = loss_of(&net);
        adam.step(&loss.backward().unwrap()).unwrap();
    }
    let last = loss_of(&net).to_scalar::<f32>().unwrap();
    assert!(last < first / 10.0, "L1 went from {first} to {last}");
}

/// A small training set on a 6 cm box with synthetic positives.
fn tiny_set(root: &std::path::Path) -> std::path::PathBuf {
    tiny_set_of(root, "box", TriMesh::cuboid([0.03; 3]))
}

/// A small training set on `mesh` with synthetic positives, in `root/name`.
fn tiny_set_of(root: &std::path::Path, name: &str, mesh: TriMesh) -> std::path::PathBuf {
    let asset =
        ObjectAsset::build(name, ObjectSource::Primitive { shape: name.into() }, mesh, Default::default())
            .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let records = (0..40)
        .map(|i| GraspRecord {
            id: i,
            source: GraspSource::Imported,
            pose: uniform_pose_in_ball(&mut rng, &Point3::new(0.0, 0.0, 0.0), 0.08),
            success: true,
            failed_stage: None,
            final_gap_m: 0.06,
            contact_cosine: Some(-1.0),
        })
        .collect();
    let origin = GraspOrigin::Imported {
        path: "test".into(),
        sha256: "0".into(),
        frame: "ngdf".into(),
        moved_by: None,
    };
    let table = GraspTable::new(&asset, origin, ShakeOptions::default(), vec![], records);
    let spec = TrainingSetOptions {
        queries: 1500,
        shard_rows: 1500,
        eval_queries: 10,
        views: ViewOptions { views: 2, points: 100, noise_m: 0.0, ..ViewOptions::default() },
        ..TrainingSetOptions::default()
    };
    let dir = root.join(if name == "box" { "set".to_string() } else { name.to_string() });
    TrainingSet::build(&asset, &table, &spec, &dir, &mut |_, _| {}).unwrap();
    dir
}

fn objects(dir: &std::path::Path) -> Vec<TrainObject> {
    let set = TrainingSet::load(dir).unwrap();
    let enc = ConstantEncoder { channels: 2, device: candle_core::Device::Cpu };
    vec![prepare_object(dir, &set, &enc, 100).unwrap()]
}

fn config(epochs: usize) -> TrainOptions {
    TrainOptions {
        epochs,
        epoch_samples: Some(512),
        batch: 64,
        adam: AdamOptions { lr: 1e-3, ..AdamOptions::default() },
        val_samples: 256,
        augment_prob: 0.0,
        seed: 5,
        ..TrainOptions::default()
    }
}

fn trainer(objs: &[TrainObject], epochs: usize) -> Trainer {
    Trainer::new(
        NgdfConfig { layers: 4, hidden: 64, latent_dim: 6, ..NgdfConfig::default() },
        EncoderSpec::Constant { channels: 2 },
        objs.iter().map(|o| o.data.clone()).collect(),
        config(epochs),
    )
    .unwrap()
}

#[test]
fn training_checkpoints_resume_exactly_and_the_field_gradient_matches_finite_differences() {
    let root = std::env::temp_dir().join(format!("ngdf-model-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let objs = objects(&tiny_set(&root));

    // Two epochs straight, against one epoch, a restart from its checkpoint, one more.
    let mut straight = trainer(&objs, 2);
    let report = straight.train(&objs, root.join("straight"), &mut |_, _| {}, &mut |_, _| {}).unwrap();
    assert_eq!(report.val_losses.len(), 2);
    assert!(report.val_losses.iter().all(|v| v.is_finite() && *v > 0.0));
    let mut first = trainer(&objs, 1);
    first.train(&objs, root.join("resumed"), &mut |_, _| {}, &mut |_, _| {}).unwrap();
    let data: Vec<_> = objs.iter().map(|o| o.data.clone()).collect();
    let mut resumed = Trainer::resume(
        root.join("resumed"),
        &NgdfConfig { layers: 4, hidden: 64, latent_dim: 6, ..NgdfConfig::default() },
        &data,
        &config(2),
    )
    .unwrap();
    assert_eq!(resumed.epoch(), 1);
    resumed.train(&objs, root.join("resumed"), &mut |_, _| {}, &mut |_, _| {}).unwrap();
    // Each checkpoint's tensors replaced the last epoch's: one file is left, the one its JSON names.
    let files: Vec<String> = std::fs::read_dir(root.join("straight"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|f| f.ends_with(".safetensors"))
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let (a, b) = (straight.tensors().unwrap(), resumed.tensors().unwrap());
    for (name, t) in &a {
        let diff = (t - &b[name]).unwrap().abs().unwrap().flatten_all().unwrap().max(0).unwrap();
        assert_eq!(
            diff.to_dtype(candle_core::DType::F64).unwrap().to_scalar::<f64>().unwrap(),
            0.0,
            "{name}"
        );
    }
    // The resumed run's log holds both epochs, as the straight run's does.
    let log = |d: &str| {
        let dir = root.join(d);
        <ngdf::model::train::checkpoint::NgdfCheckpoint as ngdf::io::Artifact>::load(&dir)
            .unwrap()
            .read_log(&dir)
            .unwrap()
    };
    let (ls, lr) = (log("straight"), log("resumed"));
    assert_eq!(ls.iter().filter(|r| r.val_loss.is_some()).count(), 2);
    assert_eq!(
        lr.iter().map(|r| (r.epoch, r.step, r.val_loss)).collect::<Vec<_>>(),
        ls.iter().map(|r| (r.epoch, r.step, r.val_loss)).collect::<Vec<_>>()
    );

    // The checkpoint loads by path and answers as the trainer's network does (to float rounding:
    // the field folds the latent into the first layer's bias and precomputes the weight norms).
    let model = FieldModel::load(root.join("straight")).unwrap();
    let cloud = vec![Point3::new(0.01, 0.0, 0.0), Point3::new(-0.01, 0.02, 0.01)];
    let field = model.for_cloud(&cloud).unwrap();
    // A constant-latent model answers for its own training set only.
    let own = TrainingSet::load(root.join("set")).unwrap();
    model.check_trained_on(&own).unwrap();
    let other = TrainingSet::load(tiny_set_of(&root, "cylinder", TriMesh::cylinder(0.03, 0.1, 24))).unwrap();
    let e = model.check_trained_on(&other).unwrap_err().to_string();
    assert!(e.contains("constant latent") && e.contains("cylinder"), "{e}");
    // An empty or non-finite cloud is refused, naming the point.
    assert!(model.for_cloud(&[]).is_err());
    let e = model.for_cloud(&[cloud[0], Point3::new(f64::NAN, 0.0, 0.0)]).err().unwrap().to_string();
    assert!(e.contains("point 1 is not finite"), "{e}");
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let poses: Vec<Pose> = (0..6).map(|_| uniform_pose_in_ball(&mut rng, &Point3::origin(), 0.3)).collect();
    let out = field.evaluate(&poses).unwrap();
    let mean = cloud.iter().map(|p| p.coords).sum::<Vector3<f64>>() / 2.0;
    let mut x = Vec::new();
    for p in &poses {
        let local = Pose::from_parts((p.translation.vector - mean).into(), p.rotation);
        ngdf::model::train::data::input_row(
            ngdf::model::net::ngdf::PoseInput::Quaternion,
            &local,
            &[[0.0; 3], [0.0; 3]],
            &mut x,
        );
    }
    let direct =
        straight.net.forward(&Tensor::from_vec(x, (6, 13), &candle_core::Device::Cpu).unwrap()).unwrap();
    let direct: Vec<Vec<f32>> = direct.to_vec2().unwrap();
    for (d, o) in direct.iter().zip(&out.distances) {
        for k in 0..5 {
            assert!((d[k] as f64 - o[k]).abs() <= 1e-5 * o[k].abs().max(1e-3), "{} vs {}", d[k], o[k]);
        }
    }
    // The pose gradient against central differences (single precision: steps of 1e-3).
    for (p, g) in poses.iter().zip(&out.gradients) {
        let (t, q) = ngdf::geometry::pose::to_pos_quat_wxyz(p);
        let base = [t[0], t[1], t[2], q[0], q[1], q[2], q[3]];
        for i in 0..7 {
            let h = 1e-3;
            let mut up = base;
            let mut down = base;
            up[i] += h;
            down[i] -= h;
            let f = |v: [f64; 7]| field.evaluate_raw(&[v]).unwrap().distances[0].iter().sum::<f64>() / 5.0;
            let fd = (f(up) - f(down)) / (2.0 * h);
            assert!(
                (fd - g[i]).abs() < 2e-3 + 0.05 * fd.abs(),
                "d/dx{i}: {} vs finite difference {fd}",
                g[i]
            );
        }
    }
    // The planner's goal gradient in joint space (J_v^T g_p + J_w^T G^T g_q) on this trained
    // field, against central differences of the field's distance along the arm's joints
    // (docs/planner.md 12.4: within 1e-2 relative, the field's ReLU kinks allowing; single precision).
    let chain = ngdf::robot::Panda::hand_chain().unwrap();
    let hand = chain.n_frames() - 1;
    let goal = |q: &[f64; 7]| {
        let frames = chain.fk(q).unwrap();
        let mut axes = [ngdf::kinematics::JointAxis::default(); 7];
        chain.joint_axes_into(&frames, &mut axes);
        ngdf::plan::goal::field_goal(&field, &frames[hand], hand, &axes).unwrap()
    };
    let mut compared = 0;
    for q in [[0.1, -0.4, 0.2, -2.0, 0.1, 1.7, 0.6], [-0.3, 0.3, -0.2, -1.6, 0.4, 2.2, -0.4]] {
        let (_, g) = goal(&q);
        let scale = g.iter().map(|v| v.abs()).fold(0.0, f64::max);
        for j in 0..7 {
            let h = 1e-3;
            let (mut up, mut down) = (q, q);
            up[j] += h;
            down[j] -= h;
            let fd = (goal(&up).0 - goal(&down).0) / (2.0 * h);
            assert!(
                (fd - g[j]).abs() <= 1e-2 * scale + 1e-4,
                "joint {j}: {} vs finite difference {fd}",
                g[j]
            );
            compared += 1;
        }
    }
    assert_eq!(compared, 14);
    let _ = std::fs::remove_dir_all(&root);
}

/// A field's gradient of the mean distance at a raw pose against central differences.
fn assert_field_gradient_matches_finite_differences(
    field: &ngdf::model::infer::field::Field,
    p: &[f64; 7],
    g: &[f64; 7],
) {
    let f = |v: [f64; 7]| field.evaluate_raw(&[v]).unwrap().distances[0].iter().sum::<f64>() / 5.0;
    for k in 0..7 {
        let h = 1e-3;
        let (mut up, mut down) = (*p, *p);
        up[k] += h;
        down[k] -= h;
        let fd = (f(up) - f(down)) / (2.0 * h);
        assert!((fd - g[k]).abs() < 2e-3 + 0.05 * fd.abs(), "d/dx{k}: {} vs finite difference {fd}", g[k]);
    }
}

#[test]
fn a_control_point_model_trains_resumes_only_as_itself_and_its_field_gradient_matches_finite_differences() {
    use ngdf::model::net::ngdf::PoseInput;
    let root = std::env::temp_dir().join(format!("ngdf-model-cp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let objs = objects(&tiny_set(&root));
    let arch = NgdfConfig { layers: 4, hidden: 64, latent_dim: 6, input: PoseInput::ControlPoints };
    let data: Vec<_> = objs.iter().map(|o| o.data.clone()).collect();
    let mut t = Trainer::new(arch, EncoderSpec::Constant { channels: 2 }, data.clone(), config(1)).unwrap();
    let report = t.train(&objs, root.join("cp"), &mut |_, _| {}, &mut |_, _| {}).unwrap();
    assert!(report.val_losses[0].is_finite() && report.val_losses[0] > 0.0);
    // A resumed run keeps its network's pose input.
    let quaternion = NgdfConfig { input: PoseInput::Quaternion, ..arch };
    let e = Trainer::resume(root.join("cp"), &quaternion, &data, &config(2)).err().unwrap().to_string();
    assert!(e.contains("ControlPoints") && e.contains("Quaternion"), "{e}");
    Trainer::resume(root.join("cp"), &arch, &data, &config(2)).unwrap();

    let model = FieldModel::load(root.join("cp")).unwrap();
    assert_eq!(model.checkpoint.architecture.input, PoseInput::ControlPoints);
    let cloud = vec![Point3::new(0.01, 0.0, 0.0), Point3::new(-0.01, 0.02, 0.01)];
    let field = model.for_cloud(&cloud).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let poses: Vec<[f64; 7]> = (0..6)
        .map(|_| ngdf::geometry::pose::to_raw(&uniform_pose_in_ball(&mut rng, &Point3::origin(), 0.3)))
        .collect();
    let out = field.evaluate_raw(&poses).unwrap();
    let reference = field.evaluate_raw_reference(&poses).unwrap();
    // The network's input is the control points: q and -q are one pose to it.
    let negated: Vec<[f64; 7]> =
        poses.iter().map(|p| std::array::from_fn(|k| if k < 3 { p[k] } else { -p[k] })).collect();
    let flipped = field.evaluate_raw(&negated).unwrap();
    for (i, p) in poses.iter().enumerate() {
        for k in 0..5 {
            let (a, b) = (out.distances[i][k], reference.distances[i][k]);
            assert!((a - b).abs() <= 1e-5 * b.abs().max(1e-3), "distance {a} vs the reference's {b}");
            assert!((a - flipped.distances[i][k]).abs() <= 1e-6, "q and -q differ");
        }
        let scale = out.gradients[i].iter().map(|v| v.abs()).fold(1e-3, f64::max);
        for k in 0..7 {
            let (a, b) = (out.gradients[i][k], reference.gradients[i][k]);
            assert!((a - b).abs() <= 1e-4 * scale, "gradient {a} vs the reference's {b}");
        }
        // The quaternion's gradient is tangent: the input does not see the quaternion's norm.
        let radial: f64 = (0..4).map(|j| out.gradients[i][3 + j] * p[3 + j]).sum();
        assert!(radial.abs() <= 1e-4 * scale, "radial component {radial}");
        assert_field_gradient_matches_finite_differences(&field, p, &out.gradients[i]);
    }
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn bad_settings_a_nan_in_a_batch_or_a_diverging_loss_stop_training_and_keep_the_last_checkpoint() {
    let root = std::env::temp_dir().join(format!("ngdf-model-nan-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let mut objs = objects(&tiny_set(&root));
    // A constant latent cannot turn with the augmentation's rotation: refused, naming the setting.
    let refused = Trainer::new(
        NgdfConfig { layers: 4, hidden: 64, latent_dim: 6, ..NgdfConfig::default() },
        EncoderSpec::Constant { channels: 2 },
        objs.iter().map(|o| o.data.clone()).collect(),
        TrainOptions { augment_prob: 0.7, ..config(1) },
    );
    let err = refused.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(err.contains("augment_prob") && err.contains("constant"), "{err}");
    let dir = root.join("run");
    let mut good = trainer(&objs, 1);
    good.train(&objs, &dir, &mut |_, _| {}, &mut |_, _| {}).unwrap();
    let tensors = |d: &std::path::Path| {
        let ckpt: ngdf::model::train::checkpoint::NgdfCheckpoint =
            ngdf::io::read_json(d.join("model.json")).unwrap();
        std::fs::read(ckpt.tensors_path(d)).unwrap()
    };
    let before = tensors(&dir);
    // A kill after the next checkpoint's tensors are written and before its JSON: the old one
    // still loads, whole.
    std::fs::write(dir.join("model-0123456789abcdef.safetensors"), b"half a checkpoint").unwrap();
    FieldModel::load(&dir).unwrap();
    for v in &mut objs[0].views {
        v.latent[0][1] = f32::NAN;
    }
    let data: Vec<_> = objs.iter().map(|o| o.data.clone()).collect();
    let mut resumed = Trainer::resume(
        &dir,
        &NgdfConfig { layers: 4, hidden: 64, latent_dim: 6, ..NgdfConfig::default() },
        &data,
        &config(2),
    )
    .unwrap();
    let err = resumed.train(&objs, &dir, &mut |_, _| {}, &mut |_, _| {}).unwrap_err().to_string();
    assert!(err.contains("non-finite") && err.contains("epoch 1"), "{err}");
    assert_eq!(tensors(&dir), before);
    FieldModel::load(&dir).unwrap();

    // A loss far above the first epoch's stops the run too (here the threshold is set so low
    // that the second epoch's first batch trips it), and the first epoch's checkpoint stays.
    let objs = objects(&root.join("set"));
    let mut t = Trainer::new(
        NgdfConfig { layers: 4, hidden: 64, latent_dim: 6, ..NgdfConfig::default() },
        EncoderSpec::Constant { channels: 2 },
        data,
        TrainOptions { divergence_factor: 1e-3, ..config(2) },
    )
    .unwrap();
    let err = t.train(&objs, root.join("blown"), &mut |_, _| {}, &mut |_, _| {}).unwrap_err().to_string();
    assert!(err.contains("diverged") && err.contains("training stopped"), "{err}");
    assert_eq!(FieldModel::load(root.join("blown")).unwrap().checkpoint.epoch, 1);
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn one_model_trains_on_two_objects_whose_latents_tell_them_apart() {
    let root = std::env::temp_dir().join(format!("ngdf-model-multi-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let enc = small_encoder();
    let dirs = [
        tiny_set_of(&root, "box", TriMesh::cuboid([0.03; 3])),
        tiny_set_of(&root, "rod", TriMesh::cylinder(0.01, 0.12, 24)),
    ];
    let objs: Vec<TrainObject> =
        dirs.iter().map(|d| prepare_object(d, &TrainingSet::load(d).unwrap(), &enc, 100).unwrap()).collect();
    // The encoder sees a box and a rod differently.
    let (a, b) = (&objs[0].views[0].latent, &objs[1].views[0].latent);
    let diff: f32 = a.iter().flatten().zip(b.iter().flatten()).map(|(x, y)| (x - y).abs()).sum();
    assert!(diff > 1e-3, "the two objects' latents coincide");
    let spec = EncoderSpec::Vn {
        config: enc.config(),
        path: "in-memory".into(),
        path_from_model: None,
        sha256: "none".into(),
        points: 100,
    };
    let mut t = Trainer::new(
        NgdfConfig { layers: 4, hidden: 64, latent_dim: 36, ..NgdfConfig::default() },
        spec,
        objs.iter().map(|o| o.data.clone()).collect(),
        config(1),
    )
    .unwrap();
    let report = t.train(&objs, root.join("run"), &mut |_, _| {}, &mut |_, _| {}).unwrap();
    assert!(report.val_losses[0].is_finite() && report.val_losses[0] > 0.0);
    let _ = std::fs::remove_dir_all(&root);
}

/// A field that is zero everywhere: the settings are refused before it is asked.
struct Flat;

impl ngdf::geometry::PoseField for Flat {
    fn mean_distance_and_gradient(&self, poses: &[[f64; 7]]) -> ngdf::Result<Vec<(f64, [f64; 7])>> {
        Ok(poses.iter().map(|_| (0.0, [0.0; 7])).collect())
    }
}

#[test]
fn training_and_level_set_settings_outside_their_domain_are_refused_by_name() {
    use ngdf::model::optim::AdamOptions;
    let base = config(1);
    let adam = |lr: f64| TrainOptions { adam: AdamOptions { lr, ..base.adam }, ..base };
    let cases = [
        (adam(-0.001), "lr"),
        (adam(0.0), "lr"),
        (adam(f64::NAN), "lr"),
        (TrainOptions { epoch_samples: Some(0), ..base }, "epoch_samples"),
        (TrainOptions { epochs: 0, ..base }, "epochs"),
        (TrainOptions { batch: 0, ..base }, "batch"),
        (TrainOptions { augment_prob: 1.5, ..base }, "augment_prob"),
        (TrainOptions { divergence_factor: f64::INFINITY, ..base }, "divergence_factor"),
        (TrainOptions { adam: AdamOptions { beta2: 1.0, ..base.adam }, ..base }, "beta2"),
    ];
    for (c, name) in cases {
        let e = c.check().unwrap_err().to_string();
        assert!(e.contains(name), "{name}: {e}");
    }
    assert!(base.check().is_ok());
    let opts = ngdf::eval::levelset::LevelSetOptions::default();
    for (o, fragment) in [
        (ngdf::eval::levelset::LevelSetOptions { steps: 0, ..opts }, "steps"),
        (ngdf::eval::levelset::LevelSetOptions { lr: 1e30, ..opts }, "learning rate"),
        (ngdf::eval::levelset::LevelSetOptions { lr: -1.0, ..opts }, "learning rate"),
    ] {
        let e = ngdf::eval::levelset::optimise_poses(&Flat, &[ngdf::geometry::Pose::identity()], &o)
            .unwrap_err()
            .to_string();
        assert!(e.contains(fragment), "{fragment}: {e}");
    }
}

/// Pretraining at a size that runs in seconds: one training and one held-out shape per family,
/// one orientation, 64-point clouds, four steps with an evaluation every two.
fn tiny_pretraining() -> ngdf::model::pretrain::artifact::PretrainConfig {
    ngdf::model::pretrain::artifact::PretrainConfig {
        train_shapes: 1,
        test_shapes: 1,
        view_groups: 1,
        points: 64,
        queries: 300,
        eval_points: 300,
        samples_per_step: 64,
        batch: 3,
        steps: 4,
        warmup_steps: 1,
        eval_every: 2,
        decoder_hidden: 16,
        decoder_blocks: 1,
        encoder: VnEncoderConfig { k: 8, hidden: 16, latent: 12, blocks: 2 },
        ..Default::default()
    }
}

#[test]
fn pretraining_measures_iou_per_family_and_view_and_a_killed_run_resumes_to_the_same_encoder() {
    use ngdf::model::pretrain::run::{PretrainEvent, pretrain_encoder};
    let root = std::env::temp_dir().join(format!("ngdf-pretrain-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let config = tiny_pretraining();
    let whole = pretrain_encoder(&config, root.join("whole"), &mut |_| {}).unwrap();
    // Two evaluations, each: three families x (single views, the fused view).
    assert_eq!(whole.losses.len(), 2);
    assert_eq!(whole.evals.len(), 12, "{:?}", whole.evals);
    for r in &whole.evals {
        assert_eq!(r.clouds, if r.views == "four" { 1 } else { 4 }, "{r:?}");
        assert!((0.0..=1.0).contains(&r.iou_050) && (0.0..=1.0).contains(&r.iou_020), "{r:?}");
        // Box-uniform points: some inside, most outside.
        assert!(r.base_rate_bce > 0.05 && r.base_rate_bce <= std::f64::consts::LN_2, "{r:?}");
        assert!(r.bce.is_finite() && r.latent_spread.is_finite(), "{r:?}");
    }
    for l in &whole.losses {
        assert!(l.bce.is_finite() && l.base_rate_bce > 0.1, "{l:?}");
    }
    assert_eq!(whole.test_iou.len(), 3);
    let names: Vec<String> = std::fs::read_dir(root.join("whole"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.starts_with("pretrain_state")), "state left behind: {names:?}");
    // A finished folder of the same settings is the answer; another's is refused.
    assert_eq!(pretrain_encoder(&config, root.join("whole"), &mut |_| panic!("recomputed")).unwrap(), whole);
    let other = ngdf::model::pretrain::artifact::PretrainConfig { seed: 1, ..config.clone() };
    let e = pretrain_encoder(&other, root.join("whole"), &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("other settings"), "{e}");

    // Killed after its first evaluation's state was written (step 3), then run again.
    let killed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        pretrain_encoder(&config, root.join("killed"), &mut |event| {
            if let PretrainEvent::Step { step: 3, .. } = event {
                panic!("killed at step 3");
            }
        })
    }));
    assert!(killed.is_err());
    assert!(root.join("killed/pretrain_state.json").is_file());
    assert!(!root.join("killed/encoder.json").exists());
    let mut steps = Vec::new();
    let resumed = pretrain_encoder(&config, root.join("killed"), &mut |event| {
        if let PretrainEvent::Step { step, .. } = event {
            steps.push(step);
        }
    })
    .unwrap();
    assert_eq!(steps, vec![3, 4], "the resumed run starts after the saved evaluation");
    assert_eq!(resumed.sha256, whole.sha256, "the resumed encoder differs from the uninterrupted one");
    assert_eq!(resumed.evals, whole.evals);
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn the_decoders_distance_head_learns_the_clamped_signed_distance_and_loads_back() {
    use ngdf::model::pretrain::artifact::{PretrainConfig, PretrainedEncoder};
    use ngdf::model::pretrain::run::pretrain_encoder;
    let root = std::env::temp_dir().join(format!("ngdf-sdf-head-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let config = PretrainConfig {
        sdf_weight: 0.5,
        overfit: true,
        steps: 400,
        eval_every: 200,
        warmup_steps: 10,
        lr: 2e-3,
        decoder_hidden: 64,
        samples_per_step: 256,
        ..tiny_pretraining()
    };
    let report = pretrain_encoder(&config, root.join("sdf"), &mut |_| {}).unwrap();
    let l1: Vec<f64> = report.losses.iter().map(|l| l.sdf_l1.expect("a distance loss")).collect();
    assert_eq!(l1.len(), 2);
    // Targets lie in [-1, 1]; the head starts near 0 and fits its three clouds' distances.
    assert!(l1.iter().all(|&v| v.is_finite() && v > 0.0 && v < 1.5), "{l1:?}");
    assert!(l1[1] < 0.7 * l1[0], "the distance loss did not fall: {l1:?} {:?}", report.losses);
    let decoder = PretrainedEncoder::load_decoder(root.join("sdf"), &candle_core::Device::Cpu).unwrap();
    let z =
        candle_core::Tensor::zeros((1, 12, 3), candle_core::DType::F32, &candle_core::Device::Cpu).unwrap();
    let p =
        candle_core::Tensor::zeros((1, 5, 3), candle_core::DType::F32, &candle_core::Device::Cpu).unwrap();
    let (logits, sdf) = decoder.forward_with_sdf(&z, &p).unwrap();
    assert_eq!(logits.dims(), &[1, 5]);
    assert_eq!(sdf.expect("the loaded decoder has its distance head").dims(), &[1, 5]);
    // Without the weight there is no head and no distance loss.
    let plain = pretrain_encoder(&tiny_pretraining(), root.join("plain"), &mut |_| {}).unwrap();
    assert!(plain.losses.iter().all(|l| l.sdf_l1.is_none()));
    let decoder = PretrainedEncoder::load_decoder(root.join("plain"), &candle_core::Device::Cpu).unwrap();
    assert!(decoder.forward_with_sdf(&z, &p).unwrap().1.is_none());
    let e = pretrain_encoder(
        &PretrainConfig { sdf_weight: -1.0, ..config.clone() },
        root.join("bad"),
        &mut |_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("sdf_weight") && e.contains("-1"), "{e}");
    let bad = PretrainConfig { fused_share: Some(1.5), ..tiny_pretraining() };
    let e = pretrain_encoder(&bad, root.join("bad"), &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("fused_share") && e.contains("1.5"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_warm_start_begins_from_the_pretrained_weights_and_refuses_another_architecture() {
    use ngdf::model::net::encoder::ShapeEncoder;
    use ngdf::model::pretrain::artifact::{PretrainConfig, PretrainedEncoder};
    use ngdf::model::pretrain::run::pretrain_encoder;
    let root = std::env::temp_dir().join(format!("ngdf-warm-start-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let base = pretrain_encoder(&tiny_pretraining(), root.join("base"), &mut |_| {}).unwrap();
    let init = root.join("base").to_string_lossy().into_owned();
    // One step at a rate too small to move a weight, every cloud a mug.
    let warm_config = PretrainConfig {
        init: Some(init.clone()),
        family_batch: Some([0, 0, 3]),
        steps: 1,
        warmup_steps: 0,
        eval_every: 1,
        lr: 1e-12,
        ..tiny_pretraining()
    };
    let warm = pretrain_encoder(&warm_config, root.join("warm"), &mut |_| {}).unwrap();
    assert_eq!(warm.init_sha256, base.sha256);
    let cold = pretrain_encoder(
        &PretrainConfig { init: None, ..warm_config.clone() },
        root.join("cold"),
        &mut |_| {},
    )
    .unwrap();
    assert!(cold.init_sha256.is_empty());
    let cloud: Vec<[f32; 3]> = (0..64)
        .map(|i| {
            let a = i as f32 * 0.7;
            [0.03 * a.cos(), 0.03 * a.sin(), 0.001 * i as f32 - 0.03]
        })
        .collect();
    let latent = |dir: &str| -> Vec<f32> {
        let e = PretrainedEncoder::load_on(root.join(dir), &candle_core::Device::Cpu).unwrap();
        e.encoder.encode(std::slice::from_ref(&cloud)).unwrap().flatten_all().unwrap().to_vec1().unwrap()
    };
    let (b, w, c) = (latent("base"), latent("warm"), latent("cold"));
    let diff = |x: &[f32], y: &[f32]| x.iter().zip(y).map(|(p, q)| (p - q).abs()).fold(0.0f32, f32::max);
    assert!(diff(&b, &w) * 100.0 < diff(&b, &c), "warm {} cold {}", diff(&b, &w), diff(&b, &c));
    // Another architecture, counts that do not make the batch, an empty path: refused by name.
    for (bad, fragment) in [
        (PretrainConfig { decoder_hidden: 8, ..warm_config.clone() }, "another architecture"),
        (PretrainConfig { family_batch: Some([1, 1, 2]), ..warm_config.clone() }, "family_batch"),
        (PretrainConfig { init: Some(" ".into()), ..warm_config.clone() }, "init"),
    ] {
        let e = pretrain_encoder(&bad, root.join("bad"), &mut |_| {}).unwrap_err().to_string();
        assert!(e.contains(fragment), "{fragment}: {e}");
    }
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_model_encodes_clouds_at_its_encoders_pretraining_count_and_refuses_another() {
    use ngdf::model::pretrain::artifact::PretrainReport;
    use ngdf::model::pretrain::run::pretrain_encoder;
    use ngdf::model::train::run::{Start, TrainingRun};
    let root = std::env::temp_dir().join(format!("ngdf-points-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let enc_dir = root.join("encoder");
    let report = pretrain_encoder(&tiny_pretraining(), &enc_dir, &mut |_| {}).unwrap();
    assert_eq!(report.config.points, 64);
    let set_dir = tiny_set(&root);
    let set = TrainingSet::load(&set_dir).unwrap();
    let run = TrainingRun {
        encoder: Some(enc_dir.clone()),
        layers: 4,
        hidden: 64,
        pose_input: ngdf::model::net::ngdf::PoseInput::Quaternion,
        config: config(1),
    };
    let prepared = run.prepare(&[(&set_dir, &set)], &root.join("model"), Start::New).unwrap();
    prepared.train(&root.join("model"), &mut ()).unwrap();
    // The start rule: a new run refuses the finished checkpoint; told to, it replaces it.
    let e = run.prepare(&[(&set_dir, &set)], &root.join("model"), Start::New).err().unwrap().to_string();
    assert!(e.contains("holds a checkpoint already") && e.contains("--replace"), "{e}");
    run.prepare(&[(&set_dir, &set)], &root.join("model"), Start::Replace).unwrap();
    let model = FieldModel::load(root.join("model")).unwrap();
    match &model.checkpoint.encoder {
        EncoderSpec::Vn { points, path_from_model, .. } => {
            assert_eq!(*points, 64);
            assert_eq!(path_from_model.as_deref(), Some("../encoder"));
        }
        other => panic!("{other:?}"),
    }
    // The model finds its encoder after the folder holding both moved (the path its run was
    // given is gone), and names both places where neither holds it.
    let moved = root.with_extension("moved");
    let _ = std::fs::remove_dir_all(&moved);
    std::fs::rename(&root, &moved).unwrap();
    let found = FieldModel::load(moved.join("model"));
    std::fs::rename(moved.join("encoder"), moved.join("elsewhere")).unwrap();
    let lost = FieldModel::load(moved.join("model")).err().map(|e| e.to_string());
    std::fs::rename(moved.join("elsewhere"), moved.join("encoder")).unwrap();
    std::fs::rename(&moved, &root).unwrap();
    found.unwrap();
    let lost = lost.unwrap();
    assert!(lost.contains("../encoder") && lost.contains(&enc_dir.display().to_string()), "{lost}");
    // A cloud of more points is sampled down to 64 (its first point first); one of fewer is refused.
    let big: Vec<Point3<f64>> =
        cloud(200, 3).iter().map(|p| Point3::new(p[0] as f64, p[1] as f64, p[2] as f64)).collect();
    model.for_cloud(&big).unwrap();
    let e = model.for_cloud(&big[..30]).err().unwrap().to_string();
    assert!(e.contains("30 points") && e.contains("64"), "{e}");
    // An encoder whose manifest says another count is refused by the model trained at 64 ...
    let mut changed: PretrainReport = ngdf::io::artifact::read_manifest(&enc_dir).unwrap();
    changed.config.points = 128;
    ngdf::io::artifact::write_manifest(&enc_dir, &changed).unwrap();
    let e = FieldModel::load(root.join("model")).unwrap_err().to_string();
    assert!(e.contains("128") && e.contains("64"), "{e}");
    // ... and by a training run on 100-point views.
    let e = run.prepare(&[(&set_dir, &set)], &root.join("model2"), Start::New).err().unwrap().to_string();
    assert!(e.contains("100 points") && e.contains("128"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn the_pretrained_encoders_latents_tell_two_held_out_bottles_apart_better_than_two_views_of_one() {
    use ngdf::model::pretrain::artifact::PretrainedEncoder;
    use ngdf::model::pretrain::data::rig_views;
    use ngdf::objects::{DEFAULT_CELL_M, Family, make_mesh};
    // The committed encoder (experiments/results/encoder.md); bottles 60, 62 and 63 are among its
    // held-out shapes (pretraining trains on seeds 0-59). 62 is 4 cm taller than 60, 63 is 6 cm
    // shorter and 1 cm slimmer than 62; bottles of nearly one size (60 and 61: 3 mm in height,
    // 7 mm in radius) are not told apart better than two views of one (ratio 1.07).
    let enc =
        PretrainedEncoder::load(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/results/encoder")).unwrap();
    assert!(enc.report.config.train_shapes <= 60);
    let n = enc.points();
    // The same architecture untrained: how far apart latents are before pretraining.
    let varmap = VarMap::new();
    let vb = VarBuilder::from_varmap(&varmap, candle_core::DType::F32, &candle_core::Device::Cpu);
    let untrained = VnEncoder::new(enc.encoder.config(), vb.pp("encoder")).unwrap();
    ngdf::model::net::init::seeded_init_kaiming(&varmap, "encoder.", 0).unwrap();
    // Each of four orientations' fused rig view, as its invariant Gram matrix Z Z^T (the latent
    // turns with the cloud; this does not).
    let grams = |encoder: &VnEncoder, seed: u64| -> Vec<Vec<f64>> {
        let mesh = make_mesh(&Family::Bottle.sample(seed), DEFAULT_CELL_M).unwrap();
        rig_views(&mesh, n, 7, 4, "bottle")
            .unwrap()
            .iter()
            .map(|v| {
                let cloud = &v.clouds.iter().find(|(fused, _)| *fused).unwrap().1;
                let mean = cloud.iter().map(|p| p.coords).sum::<Vector3<f64>>() / cloud.len() as f64;
                let c: Vec<[f32; 3]> =
                    cloud.iter().map(|p| (p.coords - mean).map(|x| x as f32).into()).collect();
                let z = encoder.encode(&[c]).unwrap().squeeze(0).unwrap().to_vec2::<f32>().unwrap();
                z.iter()
                    .flat_map(|a| z.iter().map(move |b| (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) as f64))
                    .collect()
            })
            .collect()
    };
    let dist = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    // Mean latent distance between the two bottles' views over that within one bottle's views.
    let ratio = |encoder: &VnEncoder, s: u64, t: u64| {
        let (a, b) = (grams(encoder, s), grams(encoder, t));
        let mut within = Vec::new();
        for g in [&a, &b] {
            for i in 0..g.len() {
                for j in i + 1..g.len() {
                    within.push(dist(&g[i], &g[j]));
                }
            }
        }
        let between: Vec<f64> = a.iter().flat_map(|x| b.iter().map(|y| dist(x, y))).collect();
        mean(&between) / mean(&within)
    };
    for (s, t) in [(60, 62), (62, 63)] {
        let (trained, before) = (ratio(&enc.encoder, s, t), ratio(&untrained, s, t));
        eprintln!(
            "bottles {s} and {t}: between / within latent distance {trained:.2} (untrained {before:.2})"
        );
        assert!(trained > 1.25, "bottles {s} and {t}: ratio {trained:.2}");
        assert!(
            trained > before + 0.1,
            "bottles {s} and {t}: pretraining did not separate them ({trained:.2} against {before:.2})"
        );
    }
}

#[test]
fn the_committed_encoder_reconstructs_a_held_out_bottle_and_the_recording_holds_it() {
    use ngdf::model::pretrain::eval::reconstruct_member;
    use ngdf::objects::Family;
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/results/encoder"));
    // Held-out bottle 60 from the rig's four views, decoded on a 5 mm grid.
    let r = reconstruct_member(dir, Family::Bottle, 60, true, 0.005).unwrap();
    eprintln!("bottle 60: grid IoU {:.3} (p > 0.5), {:.3} (p > 0.2)", r.iou_050, r.iou_020);
    assert!(r.iou_050 > 0.5 && r.iou_020 > 0.5, "{} {}", r.iou_050, r.iou_020);
    let surface = r.grid.surface(0.5);
    assert!(!surface.is_empty() && surface.iter().all(|(_, p)| *p > 0.5));
    // Every decoded surface node lies within a few cells of the true surface's box.
    let (lo, hi) = r.mesh.bounds().unwrap();
    let to_object = r.object_pose.inverse();
    let near = surface
        .iter()
        .filter(|(p, _)| {
            let q = to_object * p;
            (0..3).all(|a| q[a] > lo[a] - 0.02 && q[a] < hi[a] + 0.02)
        })
        .count();
    assert!(
        near as f64 > 0.95 * surface.len() as f64,
        "{near} of {} surface nodes near the bottle",
        surface.len()
    );
    // A bad grid is refused by name.
    let e = reconstruct_member(dir, Family::Bottle, 60, true, 0.0).unwrap_err().to_string();
    assert!(e.contains("grid"), "{e}");
}

#[test]
fn a_latent_frame_field_is_invariant_when_object_and_hand_turn_together_and_its_gradient_matches_finite_differences()
 {
    use ngdf::model::net::ngdf::PoseInput;
    use ngdf::model::pretrain::run::pretrain_encoder;
    use ngdf::model::train::run::{Start, TrainingRun};
    let root = std::env::temp_dir().join(format!("ngdf-latent-frame-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let enc_dir = root.join("encoder");
    pretrain_encoder(&tiny_pretraining(), &enc_dir, &mut |_| {}).unwrap();
    let set_dir = tiny_set(&root);
    let set = TrainingSet::load(&set_dir).unwrap();
    let run = |encoder: Option<std::path::PathBuf>| TrainingRun {
        encoder,
        layers: 4,
        hidden: 64,
        pose_input: PoseInput::LatentFrame,
        config: config(1),
    };
    // A constant latent has no frame: refused, naming the fault.
    let e =
        run(None).prepare(&[(&set_dir, &set)], &root.join("constant"), Start::New).err().unwrap().to_string();
    assert!(e.contains("no shape encoder"), "{e}");
    let prepared =
        run(Some(enc_dir.clone())).prepare(&[(&set_dir, &set)], &root.join("model"), Start::New).unwrap();
    prepared.train(&root.join("model"), &mut ()).unwrap();
    let model = FieldModel::load(root.join("model")).unwrap();
    let arch = model.checkpoint.architecture;
    assert_eq!(arch.input, PoseInput::LatentFrame);
    assert_eq!(arch.input_dim(), 5 * arch.latent_dim / 3, "the latent enters only through the points");

    // A cloud of the encoder's count (no sampling) and the same cloud turned about its mean.
    let pts: Vec<Point3<f64>> =
        cloud(64, 5).iter().map(|p| Point3::new(p[0] as f64 + 0.3, p[1] as f64, p[2] as f64 + 0.1)).collect();
    let mean = pts.iter().map(|p| p.coords).sum::<Vector3<f64>>() / pts.len() as f64;
    let turn =
        Pose::from_parts(
            nalgebra::Translation3::from(mean),
            uniform_rotation(&mut ChaCha8Rng::seed_from_u64(9)),
        ) * Pose::from_parts(nalgebra::Translation3::from(-mean), nalgebra::UnitQuaternion::identity());
    let turned: Vec<Point3<f64>> = pts.iter().map(|p| turn * p).collect();
    let (field, field_turned) = (model.for_cloud(&pts).unwrap(), model.for_cloud(&turned).unwrap());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let poses: Vec<Pose> = (0..6).map(|_| uniform_pose_in_ball(&mut rng, &Point3::from(mean), 0.3)).collect();
    let raw: Vec<[f64; 7]> = poses.iter().map(ngdf::geometry::pose::to_raw).collect();
    let raw_turned: Vec<[f64; 7]> = poses.iter().map(|p| ngdf::geometry::pose::to_raw(&(turn * p))).collect();
    let out = field.evaluate_raw(&raw).unwrap();
    let out_turned = field_turned.evaluate_raw(&raw_turned).unwrap();
    let reference = field.evaluate_raw_reference(&raw).unwrap();
    // The hand turned alone is another pose to the field.
    let alone = field.evaluate_raw(&raw_turned).unwrap();
    let mut moved = 0.0f64;
    for (i, p) in raw.iter().enumerate() {
        for k in 0..5 {
            let (a, b, c) = (out.distances[i][k], out_turned.distances[i][k], reference.distances[i][k]);
            assert!((a - b).abs() <= 1e-4 * a.abs().max(1e-2), "pose {i} point {k}: {a} vs turned {b}");
            assert!((a - c).abs() <= 1e-5 * c.abs().max(1e-3), "distance {a} vs the reference's {c}");
            moved = moved.max((a - alone.distances[i][k]).abs());
        }
        let scale = out.gradients[i].iter().map(|v| v.abs()).fold(1e-3, f64::max);
        for k in 0..7 {
            let (a, b) = (out.gradients[i][k], reference.gradients[i][k]);
            assert!((a - b).abs() <= 1e-4 * scale, "gradient {a} vs the reference's {b}");
        }
        assert_field_gradient_matches_finite_differences(&field, p, &out.gradients[i]);
    }
    assert!(moved > 1e-4, "turning the hand alone changed no distance ({moved})");
    let _ = std::fs::remove_dir_all(&root);
}
