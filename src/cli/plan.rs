//! `ngdf plan`

use std::path::PathBuf;

use anyhow::Context;
use ngdf::dataset::TrainingSet;
use ngdf::eval::reach::{FieldView, Method, ReachOptions, ReachWorld, Sensing};
use ngdf::grasps::{GraspTable, Positives};
use ngdf::io::Artifact;
use ngdf::model::infer::field::FieldModel;
use ngdf::model::train::checkpoint::EncoderSpec;
use ngdf::objects::asset::ObjectAsset;

/// Arguments of `ngdf plan`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The object's asset folder.
    #[arg(long)]
    object: PathBuf,
    /// The method: the NGDF, its ablations and variants, O1 and OMG (known grasps), B1-B4
    /// (the toolkit's grasp detector on the cloud).
    #[arg(long, value_parser = super::library_enum::<Method>(super::METHODS), default_value = "ngdf")]
    method: Method,
    /// Model checkpoint folder (the NGDF methods).
    #[arg(long)]
    model: Option<PathBuf>,
    /// The model's training set (a constant-latent model plans in its view 0; default: the
    /// set the checkpoint names; a shape-conditioned model needs none).
    #[arg(long)]
    data: Option<PathBuf>,
    /// The object's grasp table (O1: its successes are the known grasps).
    #[arg(long)]
    grasps: Option<PathBuf>,
    /// Which of the seeded orientations (0-based).
    #[arg(long, default_value_t = 0)]
    orientation: usize,
    /// Reach settings (TOML of `ReachOptions`: planner, goal set, execution); defaults: the paper's.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Write the trial and the plan as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write a Rerun recording of the trial.
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// The scene: `float` (Table II's: the object floating at a seeded orientation, gravity
    /// off, its pose known to the planner's obstacle) or `table` (the real-system protocol: the
    /// object settled on a table, seen by four time-of-flight cameras, segmented; the planner
    /// sees the segmented cloud only; `--orientation` is then the trial).
    #[arg(long, value_enum, default_value_t = SceneKind::Float)]
    scene: SceneKind,
    /// The cameras' noise (for the methods that read the cloud); absent: `kinect` on the table
    /// (the real-system protocol's), `none` floating (Table II's noise-free column).
    #[arg(long, value_enum)]
    noise: Option<NoiseKind>,
    /// With `--scene table`: the seed of the drop, the noise and the segmentation.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// Where `ngdf plan` puts the object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SceneKind {
    /// Floating, gravity off (Table II).
    Float,
    /// On a table, seen by noisy cameras (the real-system protocol).
    Table,
}

/// The cameras of `--noise`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NoiseKind {
    /// The time-of-flight model of an Azure Kinect (`perception::noise`).
    Kinect,
    /// Perfect cameras.
    None,
}

/// The trial's cameras for `--noise`.
fn sensing(noise: NoiseKind) -> Sensing {
    match noise {
        NoiseKind::Kinect => Sensing::Noisy,
        NoiseKind::None => Sensing::Clean,
    }
}

/// `ngdf plan --scene table`: one trial of the real-system protocol.
fn run_table(
    args: &Args,
    asset: &ObjectAsset,
    options: ReachOptions,
    view: Option<&FieldView>,
    grasps: &[ngdf::geometry::Pose],
) -> anyhow::Result<()> {
    use ngdf::eval::realworld::{RealWorldOptions, TableWorld};
    let world = TableWorld::new(asset, RealWorldOptions { reach: options, ..RealWorldOptions::default() })?;
    let sensing = sensing(args.noise.unwrap_or(NoiseKind::Kinect));
    let k = args.orientation;
    let group = world.trial_group("object", &[(args.method, view)], grasps, sensing, args.seed, k)?;
    let (trial, plan) = &group.trials[0];
    println!(
        "{} on {} on the table, trial {k} (seed {}, {} cameras): {} (paper's rule: {}); stable pose {:?}, segmented {} points (precision {:.3}, recall {:.3}), plan {:.3} s{}",
        args.method.label(),
        trial.object,
        args.seed,
        sensing.label(),
        if trial.clean_success { "held" } else { "failed" },
        trial.success,
        trial.stable_pose,
        trial.object_points,
        trial.precision,
        trial.recall,
        trial.plan_s,
        if trial.failure_stage.is_empty() {
            String::new()
        } else {
            format!("; failed at {} {}", trial.failure_stage, trial.failure_reason)
        }
    );
    if let Some(path) = &args.out {
        ngdf::io::write_json(
            path,
            &serde_json::json!({ "trial": trial, "plan": plan, "options": world.options() }),
        )?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.rrd {
        let name = format!("{} on the table by {}, trial {k}", asset.manifest.name, args.method.name());
        let properties = [("object", asset.manifest.name.clone()), ("command", "plan --scene table".into())];
        match ngdf::log::realworld::record_trial(path, &world, &group, &name, &properties)? {
            Some(file) => println!("wrote {} (open with `rerun {}`)", file.display(), path.display()),
            None => println!("no plan was made, so no recording was written"),
        }
    }
    Ok(())
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let options: ReachOptions = match &args.config {
        Some(path) => {
            ngdf::io::read_toml(path).with_context(|| format!("reach settings {}", path.display()))?
        }
        None => ReachOptions::default(),
    };
    // Every input is checked before the world is set up (seconds of work).
    options.check().context("reach settings")?;
    if args.scene == SceneKind::Float && args.orientation >= options.orientations {
        anyhow::bail!(
            "--orientation {}: the trials have {} orientations (0..={})",
            args.orientation,
            options.orientations,
            options.orientations - 1
        );
    }
    for path in [&args.out, &args.rrd].into_iter().flatten() {
        ngdf::io::check_writable(path)?;
    }
    if let Some(path) = &args.out {
        // Only an earlier plan's record is written over.
        let record = |p: &std::path::Path| {
            ngdf::io::read_json::<serde_json::Value>(p)
                .is_ok_and(|v| v.get("trial").is_some() && v.get("plan").is_some())
        };
        ngdf::io::check_replaceable(path, "a plan's record (JSON of trial and plan)", &record)?;
    }
    if let Some(path) = &args.rrd {
        ngdf::log::check_recording_path(path)?;
    }
    let asset = ObjectAsset::load(&args.object)?;
    let (model, set, grasps) = method_inputs(&args, &asset)?;
    let view = model.as_ref().map(|m| FieldView::of(m, set.as_ref())).transpose()?;
    if args.scene == SceneKind::Table {
        return run_table(&args, &asset, options, view.as_ref(), &grasps);
    }
    let world = ReachWorld::new(&asset, options)?;
    let noise = sensing(args.noise.unwrap_or(NoiseKind::None));
    let (trial, plan) = world.trial(args.method, args.orientation, view.as_ref(), &grasps, noise)?;
    print_trial(args.method, &trial);
    if let Some(path) = &args.out {
        let json = serde_json::json!({ "trial": trial, "plan": plan, "options": world.options() });
        ngdf::io::write_json(path, &json)?;
        println!("wrote {}", path.display());
    }
    if let (Some(path), Some(plan)) = (&args.rrd, &plan) {
        record_plan(path, &args, &asset, &world, &trial, plan, noise)?;
    }
    Ok(())
}

/// What the method plans from: the field (and, for a constant-latent one, its training set, of
/// this object) or the known grasps (O1, OMG; B1-B4 find theirs on the cloud).
fn method_inputs(
    args: &Args,
    asset: &ObjectAsset,
) -> anyhow::Result<(Option<FieldModel>, Option<TrainingSet>, Vec<ngdf::geometry::Pose>)> {
    if args.method.uses_goal_set() {
        if !matches!(args.method, Method::O1 | Method::Omg) {
            return Ok((None, None, Vec::new()));
        }
        let dir = args.grasps.as_ref().context("O1 and OMG need --grasps (the object's grasp table)")?;
        let table = GraspTable::load(dir)?;
        ngdf::io::artifact::same_object(
            &format!("grasp table {}", dir.display()),
            &table.manifest.object_mesh_sha256,
            &args.object.display().to_string(),
            &asset.manifest.mesh_sha256,
        )?;
        return Ok((None, None, table.positives(Positives::All)));
    }
    let dir = args.model.as_ref().context("the NGDF methods need --model")?;
    let model = FieldModel::load(dir)?;
    // A shape-conditioned model sees the trial's cloud and plans on any object; only a
    // constant-latent one needs its training set (and so its own object).
    let constant = matches!(model.checkpoint.encoder, EncoderSpec::Constant { .. });
    let data = match (&args.data, model.checkpoint.data.first()) {
        _ if !constant => None,
        (Some(d), _) => Some(d.clone()),
        (None, Some(r)) => Some(PathBuf::from(&r.path)),
        (None, None) => None,
    };
    let set = data
        .map(|d| TrainingSet::load(&d).with_context(|| format!("loading {}", d.display())))
        .transpose()?;
    if let Some(s) = &set {
        ngdf::io::artifact::same_object(
            "the model's training set",
            &s.manifest.object_mesh_sha256,
            &args.object.display().to_string(),
            &asset.manifest.mesh_sha256,
        )?;
    }
    Ok((Some(model), set, Vec::new()))
}

/// The trial's outcome, in two or three lines.
fn print_trial(method: Method, trial: &ngdf::eval::ReachTrial) {
    println!(
        "{} on {}, orientation {}: {} (clean: {}, held: {}); {} iterations in {:.3} s, final goal cost {:.4}",
        method.label(),
        trial.object,
        trial.orientation,
        if trial.success { "success" } else { "failure" },
        trial.clean_success(),
        trial.held,
        trial.iterations,
        trial.plan_s,
        trial.final_goal_cost
    );
    if let Some(run) = &trial.execution {
        println!(
            "hand ends inside the object: {}; plan penetrates: {}; arm touched the object on the way: {}; fingers {:.4} / {:.4} m; object rose {:.3} m",
            trial.hand_overlaps,
            trial.plan_penetrates,
            run.contact_during_reach,
            run.final_fingers_m[0],
            run.final_fingers_m[1],
            run.object_rise_m
        );
    }
    if trial.no_goal {
        println!("no known grasp had a reachable, collision-free goal");
    }
}

/// The trial's recording: the arm, the object, the cloud, the plan and its goal.
fn record_plan(
    path: &std::path::Path,
    args: &Args,
    asset: &ObjectAsset,
    world: &ReachWorld,
    trial: &ngdf::eval::ReachTrial,
    plan: &ngdf::plan::Plan,
    noise: ngdf::eval::Sensing,
) -> anyhow::Result<()> {
    let rec = ngdf::log::Recording::create(
        path,
        "ngdf-plan",
        &format!("{} by {}, orientation {}", asset.manifest.name, trial.method.name(), args.orientation),
        &[
            ("object", asset.manifest.name.clone()),
            ("method", trial.method.name().to_string()),
            ("orientation", args.orientation.to_string()),
            ("command", "plan".into()),
        ],
    )?;
    let robot = ngdf::log::robot::RobotDrawing::panda()?;
    let root = ngdf::log::paths::WORLD;
    ngdf::log::plan::log_trial(rec.stream(), root, &robot, world, trial, plan, noise)?;
    let blueprint = ngdf::log::plan::blueprint(&[root.to_string()]);
    println!("wrote {} (open with `rerun {}`)", rec.finish(blueprint)?.display(), path.display());
    Ok(())
}
