//! `ngdf fit`: one mesh file to a trained field, its level set and planned grasps, in one
//! command: the README's "your own object" with a named recipe (the toolkit's by default). Every
//! stage is cached by its inputs under `OUT/cache`, so a killed or repeated run resumes from
//! the last stage it finished.

use std::path::PathBuf;

use anyhow::Context;
use ngdf::eval::reach::{FieldView, Method, ReachOptions, ReachWorld, Sensing};
use ngdf::eval::{LevelSetOptions, Rate, evaluate_level_set};
use ngdf::grasps::CandidateOptions;
use ngdf::model::infer::field::FieldModel;
use ngdf::objects::import::ImportOptions;
use ngdf::pipeline;
use ngdf::pipeline::recipe::Recipe;

/// Arguments of `ngdf fit`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mesh (OBJ or STL), in metres unless --scale says otherwise.
    mesh: PathBuf,
    /// Run folder: the cache, levelset.md/json, levelset.rrd, plan.rrd and fit.md.
    #[arg(long)]
    out: PathBuf,
    /// The file's coordinates to metres (0.001 for a mesh in millimetres).
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// The object's mass (kg; default the protocol's 0.5 kg).
    #[arg(long)]
    mass_kg: Option<f64>,
    /// The recipe: `toolkit` (Table I's) or `paper` (the original's, docs/protocol.md).
    #[arg(long, value_parser = super::library_enum::<Recipe>(super::RECIPES), default_value = "toolkit")]
    recipe: Recipe,
    /// Grasp candidates to shake in MuJoCo.
    #[arg(long, default_value_t = 2000)]
    candidates: usize,
    /// Training-set queries [the recipe's: 1000000].
    #[arg(long)]
    queries: Option<usize>,
    /// Training samples in all, over the recipe's epochs [toolkit: 12000000].
    #[arg(long)]
    samples: Option<usize>,
    /// Level-set queries.
    #[arg(long, default_value_t = 50)]
    eval_queries: usize,
    /// Level-set steps.
    #[arg(long, default_value_t = 3000)]
    steps: usize,
    /// Reach-and-grasp trials (Table II's first orientations).
    #[arg(long, default_value_t = 10)]
    trials: usize,
    /// The NGDF method of the trials [default: Table II's best row, ngdf_cleared; ngdf: the paper's].
    #[arg(long, value_parser = super::library_enum::<Method>(super::METHODS), default_value = "ngdf_cleared")]
    method: Method,
    /// Planner seeds run at once, the plan of lowest final cost kept (1: the paper's planner).
    #[arg(long, default_value_t = 1)]
    seeds: usize,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let start = std::time::Instant::now();
    // Settings refused before hours of work, not after.
    if a.method.uses_goal_set() {
        anyhow::bail!("--method {}: plans with a goal set, not the fitted field", a.method.name());
    }
    ngdf::plan::PlannerOptions { seeds: a.seeds, ..Default::default() }.check().context("--seeds")?;
    ngdf::eval::ReachOptions { orientations: a.trials.max(1), ..Default::default() }
        .check()
        .context("--trials")?;
    LevelSetOptions { steps: a.steps, ..LevelSetOptions::default() }.check().context("--steps")?;
    CandidateOptions { count: a.candidates, ..CandidateOptions::default() }
        .check()
        .context("--candidates")?;
    let cache = a.out.join("cache");
    let name = ngdf::objects::import::asset_name(&a.mesh)
        .with_context(|| format!("mesh {}: no file name", a.mesh.display()))?;
    let physics = a.mass_kg.map(super::object::mass_physics).transpose()?.unwrap_or_default();
    let options = ImportOptions { scale: a.scale, ..ImportOptions::default() };
    let (asset, _) = pipeline::imported_object(&cache, &name, &a.mesh, &options, &physics)
        .with_context(|| format!("mesh {}", a.mesh.display()))?;
    println!("[1/5] object: {} ({} convex parts)", asset.manifest.name, asset.parts.len());
    let (set, model) = set_and_model(&a, &cache, &asset)?;
    let opts = LevelSetOptions { steps: a.steps, ..LevelSetOptions::default() };
    let (ls, paths, object_pose) = evaluate_level_set(&model, &set, &asset, a.eval_queries, 0, &opts)?;
    let table_md = ls.markdown();
    ngdf::io::write_json(a.out.join("levelset.json"), &ls)?;
    ngdf::io::write_atomic(a.out.join("levelset.md"), table_md.as_bytes())?;
    let properties = [("recipe", a.recipe.name().to_string()), ("command", "fit".into())];
    let run = super::demo::LevelSetRun { asset: &asset, set: &set, report: &ls, paths: &paths, object_pose };
    let title = format!("fit: level set on {}", asset.manifest.name);
    super::demo::record(&a.out.join("levelset.rrd"), "ngdf-fit", &title, &properties, &run, &table_md)?;
    println!("[4/5] level set: {} queries, clean success {}", ls.success.n, ls.clean_success);
    let reach = reach(&a, &asset, &model, &set)?;
    println!(
        "[5/5] reach and grasp ({}, {}; the object's pose given: a one-object field knows one view; privileged): clean {reach}",
        a.method.label(),
        seeds_label(a.seeds)
    );
    let md = format!(
        "# ngdf fit: {}\n\n{table_md}\nReach and grasp, {} ({}; the object's pose given, privileged), clean success over Table II's first {} orientations: {reach}.\n\n{}\n",
        asset.manifest.name,
        a.method.label(),
        seeds_label(a.seeds),
        a.trials,
        ngdf::io::made_by(
            &format!("ngdf {}", std::env::args().skip(1).collect::<Vec<_>>().join(" ")),
            start.elapsed().as_secs_f64()
        )
    );
    ngdf::io::write_atomic(a.out.join("fit.md"), md.as_bytes())?;
    println!(
        "\n{md}wrote {} (and levelset.md, levelset.json, levelset.rrd, plan.rrd)",
        a.out.join("fit.md").display()
    );
    Ok(())
}

/// Stages 2-3: the grasps labelled in MuJoCo, the training set and the trained field, each read
/// from the cache when there.
fn set_and_model(
    a: &Args,
    cache: &std::path::Path,
    asset: &ngdf::objects::asset::ObjectAsset,
) -> anyhow::Result<(ngdf::dataset::TrainingSet, FieldModel)> {
    let candidates = CandidateOptions { count: a.candidates, ..CandidateOptions::default() };
    let pb = super::progress_bar(0, "2/5", "chunks");
    pb.set_message("grasps: shaking in MuJoCo");
    let (table, _) = pipeline::grasps(cache, asset, &candidates, a.seed, &mut |done, total| {
        pb.set_length(total as u64);
        pb.set_position(done as u64);
    })?;
    pb.finish_and_clear();
    let s = &table.manifest.summary;
    println!(
        "[2/5] grasps: {} candidates, {} held, {} after the filter",
        s.candidates, s.positives, s.positives_filtered
    );
    let mut data = a.recipe.data();
    data.queries = a.queries.unwrap_or(data.queries);
    let spec = ngdf::dataset::TrainingSetOptions {
        eval_queries: a.eval_queries.max(10),
        ..data.training_set_options(a.seed)
    };
    let (set, set_dir) = pipeline::dataset(cache, asset, &table, &spec, &mut |_, _| {})?;
    let mut m = a.recipe.model();
    if let Some(samples) = a.samples {
        m.epoch_samples = Some(samples.div_ceil(m.epochs).max(1));
    }
    let steps = m.steps(set.queries.len());
    let m = m.with_warmup_within(steps);
    let pb = super::progress_bar(steps, "3/5", "steps");
    pb.set_message(format!("training ({} x {}, {} recipe)", m.layers, m.hidden, a.recipe.name()));
    let model_dir = pipeline::single_object_model(
        cache,
        &set,
        &set_dir,
        m.network(),
        &m.train_options(a.seed),
        &mut |step, _| pb.set_position(step),
    )?;
    pb.finish_and_clear();
    let model = FieldModel::load(&model_dir)?;
    println!(
        "[3/5] training set of {} queries; model: {} epochs, in {}",
        set.queries.len(),
        model.checkpoint.epoch,
        model_dir.display()
    );
    Ok((set, model))
}

/// What the planner's seeds are, in words.
fn seeds_label(seeds: usize) -> String {
    if seeds == 1 { "one planner seed, the paper's".into() } else { format!("{seeds} planner seeds") }
}

/// Stage 5: the method's plans (by default the field's grasp moved clear of the cloud and
/// reached along its approach: Table II's best NGDF row) at each of the first `trials`
/// orientations; the first recorded.
fn reach(
    a: &Args,
    asset: &ngdf::objects::asset::ObjectAsset,
    model: &FieldModel,
    set: &ngdf::dataset::TrainingSet,
) -> anyhow::Result<Rate> {
    let mut options = ReachOptions { orientations: a.trials.max(1), ..ReachOptions::default() };
    options.planner.seeds = a.seeds;
    let world = ReachWorld::new(asset, options)?;
    let view = FieldView::of(model, Some(set))?;
    let robot = ngdf::log::robot::RobotDrawing::panda()?;
    let rec = ngdf::log::Recording::create(
        a.out.join("plan.rrd"),
        "ngdf-fit",
        &format!("fit: a reach and grasp of {}", asset.manifest.name),
        &[("object", asset.manifest.name.clone()), ("command", "fit".into())],
    )?;
    let mut clean = 0;
    for k in 0..a.trials {
        let (trial, plan) = world.trial(a.method, k, Some(&view), &[], Sensing::Clean)?;
        clean += trial.clean_success() as usize;
        if let (0, Some(plan)) = (k, &plan) {
            ngdf::log::plan::log_trial(
                rec.stream(),
                ngdf::log::paths::WORLD,
                &robot,
                &world,
                &trial,
                plan,
                Sensing::Clean,
            )?;
        }
    }
    rec.finish(ngdf::log::plan::blueprint(&[ngdf::log::paths::WORLD.to_string()]))?;
    Ok(Rate::new(clean, a.trials))
}
