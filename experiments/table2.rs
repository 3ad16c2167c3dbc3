//! The paper's Table II (with Table III's ablations): reach-and-grasp planning with the NGDF as
//! goal cost against the O1 baseline, over a bottle, a bowl and a mug at 30 seeded orientations
//! each, executed by the simulated Panda: success as the paper scores it and clean (a hand
//! that ends inside the object has failed), with n and exact 95% Clopper-Pearson intervals,
//! plan time median and 95th percentile, the final goal cost, and how often the arm touched the
//! object on the way, beside the paper's numbers.
//!
//! `cargo run --release --bin table2 -- experiments/table2.toml`. The models are Table I's
//! (its config names them; they are built, or read from its cache). Results go to the config's
//! `out` folder: trials.parquet, trials.csv, table2.md, table2.rrd, config.toml.

ngdf::use_mimalloc!();

use std::path::PathBuf;

use anyhow::Context;
use ngdf::eval::Rate;
use ngdf::eval::reach::{FieldView, Method, ReachOptions, ReachTrial, ReachWorld};
use ngdf::grasps::Positives;
use ngdf::model::field::FieldModel;
use polars::prelude::SerWriter;
use serde::{Deserialize, Serialize};

/// The experiment's parameters.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Config {
    /// Table I's config: its objects, grasp tables and models.
    table1: PathBuf,
    /// The models trained on these positives.
    positives: Positives,
    /// Results folder.
    out: PathBuf,
    /// The methods, in the table's order.
    methods: Vec<Method>,
    /// The trials.
    #[serde(default)]
    reach: ReachOptions,
}

fn rate_cell(r: &Rate) -> String {
    format!("{:.2} [{:.2}, {:.2}] ({}/{})", r.rate, r.lo, r.hi, r.successes, r.n)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

/// One row of the table: a method on one object or on all.
struct Summary {
    method: Method,
    object: String,
    success: Rate,
    clean: Rate,
    held: Rate,
    overlap: Rate,
    holds: Rate,
    contact: Rate,
    penetrates: Rate,
    ik_failed: usize,
    no_goal: usize,
    plan_median_s: f64,
    plan_p95_s: f64,
}

fn summarise(method: Method, object: &str, trials: &[&ReachTrial]) -> Summary {
    let n = trials.len();
    let count = |f: &dyn Fn(&ReachTrial) -> bool| trials.iter().filter(|t| f(t)).count();
    let mut times: Vec<f64> = trials.iter().map(|t| t.plan_s).collect();
    times.sort_by(f64::total_cmp);
    Summary {
        method,
        object: object.to_string(),
        success: Rate::exact(count(&|t| t.success), n),
        clean: Rate::exact(count(&|t| t.clean_success()), n),
        held: Rate::exact(count(&|t| t.held), n),
        overlap: Rate::exact(count(&|t| t.hand_overlaps), n),
        holds: Rate::exact(count(&|t| t.final_pose_holds), n),
        contact: Rate::exact(count(&|t| t.execution.as_ref().is_some_and(|e| e.contact_during_reach)), n),
        penetrates: Rate::exact(count(&|t| t.plan_penetrates), n),
        ik_failed: count(&|t| t.ik_failed),
        no_goal: count(&|t| t.no_goal),
        plan_median_s: percentile(&times, 0.5),
        plan_p95_s: percentile(&times, 0.95),
    }
}

/// Every trial of every method on each of Table I's objects; one NGDF and one O1 plan (the first
/// object's first orientation) recorded into `rec`.
fn run_trials(
    config: &Config,
    t1: &ngdf::pipeline::table1::Config,
    rec: &ngdf::log::Recording,
) -> anyhow::Result<(Vec<ReachTrial>, Vec<String>)> {
    let robot = ngdf::log::robot::RobotDrawing::panda()?;
    let mut trials: Vec<ReachTrial> = Vec::new();
    let mut roots = Vec::new();
    for (fi, &family) in t1.families.iter().enumerate() {
        // Table I's first object of the family and its first training seed.
        let object_seed = *t1.object_seeds.first().context("Table I's config lists no object seed")?;
        let a = ngdf::pipeline::table1::artifacts(
            t1,
            family,
            object_seed,
            t1.train_seeds()[0],
            config.positives,
        )?;
        let model = FieldModel::load(&a.model_dir)?;
        let view = FieldView::of(&model, Some(&a.set))?;
        let known = a.table.positives(Positives::All);
        let world = ReachWorld::new(&a.asset, config.reach)?;
        for &method in &config.methods {
            let began = std::time::Instant::now();
            let mut held = 0;
            for k in 0..config.reach.orientations {
                let (trial, plan) = world.trial(method, k, Some(&view), &known)?;
                held += trial.clean_success() as usize;
                if fi == 0
                    && k == 0
                    && matches!(method, Method::Ngdf | Method::O1)
                    && let Some(plan) = &plan
                {
                    let pose = world.object_pose(k)?;
                    let cloud = world.cloud(&pose, k as u64)?;
                    let goal =
                        plan.final_goal.map(|_| world.chain.tip_pose(plan.trajectory.last())).transpose()?;
                    let root = format!("{}/{}/{method:?}", ngdf::log::paths::WORLD, a.asset.manifest.name);
                    let scene = ngdf::log::plan::PlanScene {
                        robot: &robot,
                        object: &a.asset.mesh,
                        object_pose: pose,
                        cloud: &cloud,
                        plan,
                        goal_grasp: goal,
                        trial: Some(&trial),
                    };
                    ngdf::log::plan::log_plan(rec.stream(), &root, &scene)?;
                    roots.push(root);
                }
                trials.push(trial);
            }
            println!(
                "{} {}: clean {held}/{} in {:.0} s",
                a.asset.manifest.name,
                method.label(),
                config.reach.orientations,
                began.elapsed().as_secs_f64()
            );
        }
    }
    Ok((trials, roots))
}

/// Each method's row over all objects, then one per object.
fn rows(config: &Config, trials: &[ReachTrial]) -> Vec<Summary> {
    let mut objects: Vec<String> = trials.iter().map(|t| t.object.clone()).collect();
    objects.dedup();
    let mut rows = Vec::new();
    for &method in &config.methods {
        let all: Vec<&ReachTrial> = trials.iter().filter(|t| t.method == method).collect();
        rows.push(summarise(method, "all", &all));
        for o in &objects {
            let of: Vec<&ReachTrial> = all.iter().copied().filter(|t| &t.object == o).collect();
            rows.push(summarise(method, o, &of));
        }
    }
    rows
}

/// The table as markdown, with what each column means and where it was measured.
fn markdown(config: &Config, rows: &[Summary], secs: f64) -> String {
    let mut md = String::from(
        "| method | object | success, paper's rule (95% CI) | clean success (95% CI) | paper | held and lifted | hand ends in object | final pose holds in the labelling trial | arm touched object on the way | plan penetrates | IK failed | no goal | plan time median / p95 (s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let paper = match (r.object.as_str(), r.method.paper_success()) {
            ("all", Some(p)) => format!("{p:.2}"),
            _ => String::new(),
        };
        md.push_str(&format!(
            "| {} | {} | {} | {} | {paper} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {:.3} / {:.3} |\n",
            r.method.label(),
            r.object,
            rate_cell(&r.success),
            rate_cell(&r.clean),
            r.held.rate,
            r.overlap.rate,
            r.holds.rate,
            r.contact.rate,
            r.penetrates.rate,
            r.ik_failed,
            r.no_goal,
            r.plan_median_s,
            r.plan_p95_s
        ));
    }
    md.push_str(&format!(
        "\nThe paper's rule: both fingers still open more than 1 mm after the lift. Clean: that, and the open\n\
         hand did not end inside the object. Held and lifted: both pads on the object at the end and it rose\n\
         at least 0.25 m. Final pose holds: the last waypoint's hand pose, outside the object, holds in the\n\
         floating-hand shaking trial that labelled the grasps (is the plan's end a grasp, apart from the reach). Intervals: exact 95% Clopper-Pearson (the paper's). The NGDF rows use Table I's\n\
         {:?}-positive models, which have a constant latent: each sees the object in its training view's frame,\n\
         with the object's pose given (as the original's obstacle grid had it), not through a cloud.\n\
         {} orientations per object (rotation seed {}); {secs:.0} s wall on this machine ({}).\n",
        config.positives,
        config.reach.orientations,
        config.reach.rotation_seed,
        ngdf::io::cpu_model()
    ));
    md
}

fn main() -> anyhow::Result<()> {
    ngdf::model::flush_subnormals();
    let path = std::env::args().nth(1).context("usage: table2 CONFIG.toml")?;
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {path}"))?;
    let config: Config = toml::from_str(&text).with_context(|| format!("config {path}"))?;
    let t1_text = std::fs::read_to_string(&config.table1)
        .with_context(|| format!("reading Table I's config {}", config.table1.display()))?;
    let t1 = ngdf::pipeline::table1::Config::from_toml(&t1_text, &config.table1.display().to_string())?;
    // Every field of both configs before any work.
    config.reach.check().with_context(|| format!("config {path}: [reach]"))?;
    if config.methods.is_empty() {
        anyhow::bail!("config {path}: field `methods` lists no method");
    }
    let start = std::time::Instant::now();
    std::fs::create_dir_all(&config.out)?;
    let rec = ngdf::log::Recording::create(
        config.out.join("table2.rrd"),
        "ngdf-table2",
        "Table II: reach and grasp",
        &[("config", path.clone()), ("command", "table2".into())],
    )?;
    let (trials, roots) = run_trials(&config, &t1, &rec)?;
    rec.finish(ngdf::log::plan::blueprint(&roots))?;
    let secs = start.elapsed().as_secs_f64();
    let md = markdown(&config, &rows(&config, &trials), secs);
    ngdf::io::write_atomic(config.out.join("table2.md"), md.as_bytes())?;
    ngdf::io::write_atomic(config.out.join("config.toml"), text.as_bytes())?;
    let mut df = ngdf::eval::reach::trials_frame(&trials)?;
    ngdf::io::write_parquet(config.out.join("trials.parquet"), &mut df)?;
    let mut csv = Vec::new();
    polars::prelude::CsvWriter::new(&mut csv).finish(&mut df)?;
    ngdf::io::write_atomic(config.out.join("trials.csv"), &csv)?;
    print!("\n{md}");
    println!("wrote {} (and trials.parquet, trials.csv, table2.rrd)", config.out.join("table2.md").display());
    Ok(())
}
