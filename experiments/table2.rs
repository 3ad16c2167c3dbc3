//! The paper's Table II (with Table III's ablations): reach-and-grasp planning with the NGDF as
//! goal cost against the O1 baseline, over a bottle, a bowl and a mug at 30 seeded orientations
//! each, executed by the simulated Panda: success as the paper scores it and clean (a hand
//! that ends inside the object has failed), with n and exact 95% Clopper-Pearson intervals,
//! plan time median and 95th percentile, the final goal cost, and how often the arm touched the
//! object on the way, beside the paper's numbers.
//!
//! `cargo run --release --bin table2 -- experiments/configs/table2/table2.toml`. The models are Table I's
//! (its config names them; they are built, or read from its cache). Results go to the config's
//! `out` folder: trials.parquet, trials.csv, table2.md, table2.rrd, config.toml.

ngdf::use_mimalloc!();

mod common;

use std::path::PathBuf;

use anyhow::Context;
use ngdf::eval::Rate;
use ngdf::eval::reach::{FieldView, Method, ReachOptions, ReachTrial, ReachWorld, Sensing};
use ngdf::eval::split::Split;
use ngdf::grasps::Positives;
use ngdf::io::journal::Journal;
use ngdf::model::infer::field::FieldModel;
use ngdf::pipeline::shape_field::{self, FieldSpec};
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
    /// Working folder: the trial journal (a killed run resumes), the tables, the recording.
    out: PathBuf,
    /// The split (`ngdf::eval::split`): its trial seed is the orientations' rotation seed.
    split: Split,
    /// The rows on Table I's models and the baselines: O1 and OMG (known grasps at the true
    /// pose: privileged), B1-B4 (the detector on the cloud), the NGDF methods on Table I's
    /// constant-latent models (the object's pose given: privileged), in the table's order.
    methods: Vec<Method>,
    /// The NGDF methods run on each of `fields`, the trial's cloud through the encoder.
    #[serde(default)]
    cloud_methods: Vec<Method>,
    /// Shape-conditioned fields (the paper's models took the encoder's latent of the cloud).
    #[serde(default)]
    fields: Vec<FieldSpec>,
    /// The pretrained encoder of `fields`.
    #[serde(default)]
    encoder: Option<PathBuf>,
    /// The cameras of every row that reads the cloud (B1-B4, the fields' rows); the others see
    /// none and run once.
    #[serde(default = "noise_free")]
    sensing: Vec<Sensing>,
    /// The trials (their `rotation_seed` is the split's).
    #[serde(default)]
    reach: ReachOptions,
}

fn noise_free() -> Vec<Sensing> {
    vec![Sensing::Clean]
}

/// A row of the table: a method, what it plans from, and the cameras.
#[derive(Debug, Clone, PartialEq)]
struct Row {
    method: Method,
    /// The shape-conditioned field's name (the cloud through the encoder); `None`: Table I's
    /// model (pose given) or a goal-set method.
    field: Option<String>,
    sensing: Sensing,
}

impl Row {
    /// Its key in the journal.
    fn key(&self) -> String {
        format!("{:?}|{}|{:?}", self.method, self.field.as_deref().unwrap_or("-"), self.sensing)
    }

    /// What the planner is given beyond the arm.
    fn input(&self) -> String {
        match (self.method, &self.field) {
            (Method::O1 | Method::Omg, _) => "known grasps, object pose given (privileged)".into(),
            (m, _) if m.uses_goal_set() => "detector on the cloud".into(),
            (_, None) => "Table I's model, object pose given (privileged)".into(),
            (_, Some(f)) => format!("{f} field, from the cloud"),
        }
    }

    /// Whether it reads the cameras.
    fn reads_cloud(method: Method, field: bool) -> bool {
        matches!(method, Method::B1 | Method::B2 | Method::B3 | Method::B4) || field
    }
}

/// Every row of `config`, in the table's order.
fn table_rows(config: &Config) -> Vec<Row> {
    let mut rows = Vec::new();
    for &method in &config.methods {
        let conditions = if Row::reads_cloud(method, false) { config.sensing.clone() } else { noise_free() };
        rows.extend(conditions.into_iter().map(|sensing| Row { method, field: None, sensing }));
    }
    for f in &config.fields {
        for &method in &config.cloud_methods {
            for &sensing in &config.sensing {
                rows.push(Row { method, field: Some(f.name.clone()), sensing });
            }
        }
    }
    rows
}

/// A finished trial in the journal.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Entry {
    row: String,
    trial: ReachTrial,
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
    row: Row,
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

fn summarise(row: &Row, object: &str, trials: &[&ReachTrial]) -> Summary {
    let n = trials.len();
    let count = |f: &dyn Fn(&ReachTrial) -> bool| trials.iter().filter(|t| f(t)).count();
    let mut times: Vec<f64> = trials.iter().map(|t| t.plan_s).collect();
    times.sort_by(f64::total_cmp);
    // Pooled over objects ("all"), the trials of one object are not independent: the exact
    // interval widened to the cluster bootstrap's over the objects (one object: unchanged).
    let pooled = |f: &dyn Fn(&ReachTrial) -> bool| {
        let rate = Rate::exact(count(f), n);
        let mut objects: Vec<&str> = trials.iter().map(|t| t.object.as_str()).collect();
        objects.sort_unstable();
        objects.dedup();
        if objects.len() < 2 {
            return rate;
        }
        let clusters: Vec<(usize, usize)> = objects
            .iter()
            .map(|o| {
                let of = || trials.iter().filter(|t| t.object == *o);
                (of().filter(|t| f(t)).count(), of().count())
            })
            .collect();
        rate.widened_over(&clusters, 0)
    };
    Summary {
        row: row.clone(),
        object: object.to_string(),
        success: pooled(&|t| t.success),
        clean: pooled(&|t| t.clean_success()),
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

/// The trials so far: the journal, its entries and where each (row key, object, orientation)
/// is among them, the recording's roots, and the pace of the trials this invocation ran.
struct Trials {
    journal: Journal,
    done: Vec<Entry>,
    index: std::collections::HashMap<(String, String, usize), usize>,
    roots: Vec<String>,
    /// Seconds in the trials this invocation ran (not the models' training), for the estimate.
    trial_s: f64,
    ran: usize,
    total: usize,
}

impl Trials {
    /// Runs `row`'s orientations on `world` not yet journalled (and those to be recorded),
    /// journalling each; returns its clean successes.
    fn row(
        &mut self,
        world: &ReachWorld,
        row: &Row,
        view: Option<&FieldView>,
        known: &[ngdf::geometry::Pose],
        record: Option<(&ngdf::log::Recording, &ngdf::log::robot::RobotDrawing)>,
    ) -> anyhow::Result<usize> {
        let (key, name) = (row.key(), world.asset.manifest.name.clone());
        let mut clean = 0;
        for k in 0..world.options().orientations {
            let recorded = record.filter(|_| k == 0);
            let id = (key.clone(), name.clone(), k);
            let previous = self.index.get(&id).copied();
            if let Some(i) = previous
                && recorded.is_none()
            {
                clean += self.done[i].trial.clean_success() as usize;
                continue;
            }
            let trial_began = std::time::Instant::now();
            let (trial, plan) = world.trial(row.method, k, view, known, row.sensing)?;
            self.trial_s += trial_began.elapsed().as_secs_f64();
            clean += trial.clean_success() as usize;
            if let (Some((rec, robot)), Some(plan)) = (recorded, &plan) {
                let root = format!("{}/{name}/{}", ngdf::log::paths::WORLD, row.method.name());
                ngdf::log::plan::log_trial(rec.stream(), &root, robot, world, &trial, plan, row.sensing)?;
                self.roots.push(root);
            }
            if previous.is_none() {
                let entry = Entry { row: key.clone(), trial };
                self.journal.append(&entry)?;
                self.index.insert(id, self.done.len());
                self.done.push(entry);
                self.ran += 1;
            }
        }
        Ok(clean)
    }

    /// A row's line: its clean successes, time, and the trials done and left.
    fn print_row(
        &self,
        object: &str,
        row: &Row,
        clean: usize,
        orientations: usize,
        began: std::time::Instant,
    ) {
        println!(
            "{object} {} ({}, {}): clean {clean}/{orientations} in {:.0} s; {}/{} trials done, about {:.0} s left",
            row.method.label(),
            row.input(),
            row.sensing.label(),
            began.elapsed().as_secs_f64(),
            self.done.len().min(self.total),
            self.total,
            self.eta_s()
        );
    }

    /// Seconds left at the pace of the trials this invocation ran.
    fn eta_s(&self) -> f64 {
        let pace = self.trial_s / self.ran.max(1) as f64;
        pace * self.total.saturating_sub(self.done.len().min(self.total)) as f64
    }
}

/// The family's shape-conditioned fields of the config, trained or read from the cache (none
/// when no row reads the cloud).
fn family_fields(
    config: &Config,
    t1: &ngdf::pipeline::table1::Table1Config,
    family: ngdf::objects::Family,
) -> anyhow::Result<std::collections::HashMap<String, FieldModel>> {
    let mut fields = std::collections::HashMap::new();
    if !config.cloud_methods.is_empty() {
        for f in &config.fields {
            let encoder = config.encoder.as_ref().context("`fields` need an `encoder`")?;
            let dir = shape_field::category_field(t1, encoder, f, family, &mut |l| eprintln!("{l}"))?;
            fields.insert(f.name.clone(), FieldModel::load(&dir)?);
        }
    }
    Ok(fields)
}

/// Every trial of every row on each of Table I's objects, those in the journal read back, the
/// others run and journalled; one plan of the first object's first orientation by O1 and by the
/// first NGDF row recorded into `rec`.
fn run_trials(
    config: &Config,
    t1: &ngdf::pipeline::table1::Table1Config,
    rec: &ngdf::log::Recording,
) -> anyhow::Result<(Vec<Entry>, Vec<String>)> {
    let robot = ngdf::log::robot::RobotDrawing::panda()?;
    let rows = table_rows(config);
    let (journal, done) = Journal::open::<Entry>(&config.out.join("trials.jsonl"))?;
    let index = done
        .iter()
        .enumerate()
        .map(|(i, e)| ((e.row.clone(), e.trial.object.clone(), e.trial.orientation), i))
        .collect();
    let reach = ReachOptions { rotation_seed: config.split.trial_seed(), ..config.reach };
    let total = rows.len() * t1.families.len() * reach.orientations;
    let mut trials = Trials { journal, done, index, roots: Vec::new(), trial_s: 0.0, ran: 0, total };
    // The first NGDF row's first trial is recorded beside O1's.
    let first_field = rows.iter().find(|r| !r.method.uses_goal_set()).cloned();
    for (fi, &family) in t1.families.iter().enumerate() {
        // Table I's first object of the family and its first training seed.
        let object_seed = *t1.object_seeds.first().context("Table I's config lists no object seed")?;
        // Table I's model only where a row plans on it (pose given); the rest need its inputs.
        let pose_given_rows = config.methods.iter().any(|m| !m.uses_goal_set());
        let (asset, table, set, model) = if pose_given_rows {
            let a = ngdf::pipeline::table1::artifacts_saying(
                t1,
                family,
                object_seed,
                t1.train_seeds()[0],
                config.positives,
                &mut |l| eprintln!("{l}"),
            )?;
            let model = FieldModel::load(&a.model_dir)?;
            (a.asset, a.table, a.set, Some(model))
        } else {
            let i =
                ngdf::pipeline::table1::inputs_saying(t1, family, object_seed, config.positives, &mut |l| {
                    eprintln!("{l}")
                })?;
            (i.asset, i.table, i.set, None)
        };
        let pose_given = model.as_ref().map(|m| FieldView::of(m, Some(&set))).transpose()?;
        let fields = family_fields(config, t1, family)?;
        let cloud_views: std::collections::HashMap<&String, FieldView> =
            fields.iter().map(|(n, m)| (n, FieldView::Cloud(m))).collect();
        let known = table.positives(Positives::All);
        let world = ReachWorld::new(&asset, reach)?;
        for row in &rows {
            let view = match &row.field {
                Some(f) => Some(&cloud_views[f]),
                None if row.method.uses_goal_set() => None,
                None => Some(pose_given.as_ref().context("a pose-given row without Table I's model")?),
            };
            let recorded = fi == 0
                && (row.method == Method::O1 && row.field.is_none() || Some(row) == first_field.as_ref());
            let row_began = std::time::Instant::now();
            let clean = trials.row(&world, row, view, &known, recorded.then_some((rec, &robot)))?;
            trials.print_row(&asset.manifest.name, row, clean, reach.orientations, row_began);
        }
    }
    Ok((trials.done, trials.roots))
}

/// Each row over all objects, then one per object.
fn rows(config: &Config, done: &[Entry]) -> Vec<Summary> {
    let mut objects: Vec<String> = done.iter().map(|e| e.trial.object.clone()).collect();
    objects.sort();
    objects.dedup();
    let mut out = Vec::new();
    for row in table_rows(config) {
        let all: Vec<&ReachTrial> = done.iter().filter(|e| e.row == row.key()).map(|e| &e.trial).collect();
        out.push(summarise(&row, "all", &all));
        for o in &objects {
            let of: Vec<&ReachTrial> = all.iter().copied().filter(|t| &t.object == o).collect();
            out.push(summarise(&row, o, &of));
        }
    }
    out
}

/// The table as markdown, with what each column means and where it was measured.
fn markdown(config: &Config, rows: &[Summary], secs: f64, command: &str) -> String {
    let mut md = format!(
        "Split: **{}** (rotation seed {}). The NGDF rows \"from the cloud\" give the field the encoder's latent of the trial's \
         four-camera cloud and nothing else of the object; rows marked privileged are given what a robot would not know \
         (the object's pose; O1 and OMG also its labelled grasps). Every planner's collision cost is the object's \
         true distance grid at its true pose, as the original's was (privileged for all rows alike).\n\n",
        config.split.label(),
        config.split.trial_seed()
    );
    md.push_str(&match config.reach.planner.seeds {
        1 => "Planner: one seed, the paper's (the IK start).\n\n".to_string(),
        k => format!(
            "Planner: **{k} seeds** in lockstep for every NGDF row (`PlannerOptions::seeds`: the paper's IK start and its target \
             turned about the vertical out to a quarter turn, the feasible plan of lowest final cost kept; docs/planning.md).\n\n"
        ),
    });
    md.push_str(
        "| method | input | cameras | object | success, paper's rule (95% CI) | clean success (95% CI) | paper | held and lifted | hand ends in object | final pose holds in the labelling trial | arm touched object on the way | plan penetrates | IK failed | no goal | plan time median / p95 (s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let paper = match (r.object.as_str(), r.row.method.paper_success()) {
            ("all", Some(p)) => format!("{p:.2}"),
            _ => String::new(),
        };
        let cameras = if Row::reads_cloud(r.row.method, r.row.field.is_some())
            || matches!(r.row.method, Method::NgdfCleared | Method::NgdfCentred)
        {
            r.row.sensing.label()
        } else {
            "none"
        };
        md.push_str(&format!(
            "| {} | {} | {cameras} | {} | {} | {} | {paper} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {:.3} / {:.3} |\n",
            r.row.method.label(),
            r.row.input(),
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
    // Said only where some row plans on Table I's models (a run of from-cloud rows trains none).
    let pose_given_note = if config.methods.iter().any(|m| !m.uses_goal_set()) {
        format!(
            "Table I's models are its {:?}-positive ones, with a constant latent: each sees the object in its training view's \
             frame, with the object's pose given. ",
            config.positives
        )
    } else {
        String::new()
    };
    md.push_str(&format!(
        "\nThe paper's rule: both fingers still open more than 1 mm after the lift. Clean: that, and the open\n\
         hand did not end inside the object. Held and lifted: both pads on the object at the end and it rose\n\
         at least 0.25 m. Final pose holds: the last waypoint's hand pose, outside the object, holds in the\n\
         floating-hand shaking trial that labelled the grasps (is the plan's end a grasp, apart from the reach). Intervals: exact 95% Clopper-Pearson (the paper's); over\n\
         all objects, the wider at each end of that and the two-stage cluster bootstrap over the objects (`Rate::widened_over`: one object's\n\
         trials are not independent).\n\
         {}Cameras: noise-free (the paper's simulation) or noisy (the real-system protocol's\n\
         time-of-flight model, `perception::noise`, then the jump-edge filter, outliers and DBSCAN); `none` for a row that reads no cloud.\n\
         {} orientations per object; made by `{command}` at commit {} on {}, {secs:.0} s wall for this invocation (trials already in\n\
         the journal are read back, not rerun).\n",
        pose_given_note,
        config.reach.orientations,
        ngdf::io::git_commit(),
        ngdf::io::cpu_model()
    ));
    md
}

impl Config {
    /// Every field before any work: some method, cloud methods with their fields and
    /// encoder, cameras, and the rotation seed the split's.
    fn check(&self, path: &str) -> anyhow::Result<()> {
        let config = self;
        config.reach.check().with_context(|| format!("config {path}: [reach]"))?;
        if config.methods.is_empty() && config.cloud_methods.is_empty() {
            anyhow::bail!("config {path}: `methods` and `cloud_methods` list no method");
        }
        if config.cloud_methods.iter().any(|m| m.uses_goal_set()) {
            anyhow::bail!(
                "config {path}: `cloud_methods` take the NGDF methods (a goal-set method plans on no field)"
            );
        }
        if !config.cloud_methods.is_empty() && (config.fields.is_empty() || config.encoder.is_none()) {
            anyhow::bail!("config {path}: `cloud_methods` need `fields` and their `encoder`");
        }
        if config.sensing.is_empty() {
            anyhow::bail!("config {path}: `sensing` lists no cameras");
        }
        if config.reach.rotation_seed != 0 && config.reach.rotation_seed != config.split.trial_seed() {
            anyhow::bail!(
                "config {path}: [reach] rotation_seed = {} is the split's to choose ({} for {})",
                config.reach.rotation_seed,
                config.split.trial_seed(),
                config.split.label()
            );
        }
        Ok(())
    }
}

/// Every trial in the table's row order, as trials.parquet and trials.csv, with its input,
/// cameras and split.
fn write_trials(config: &Config, done: &[Entry]) -> anyhow::Result<()> {
    let order = table_rows(config);
    let mut sorted: Vec<&Entry> = done.iter().collect();
    sorted.sort_by_key(|e| order.iter().position(|r| r.key() == e.row));
    let trials: Vec<ReachTrial> = sorted.iter().map(|e| e.trial.clone()).collect();
    let mut df = ngdf::eval::reach::trials_frame(&trials)?;
    let of_row = |f: &dyn Fn(&Row) -> String| -> Vec<String> {
        sorted.iter().map(|e| order.iter().find(|r| r.key() == e.row).map_or_else(String::new, f)).collect()
    };
    df.with_column(polars::prelude::Column::new("input".into(), of_row(&|r| r.input())))?;
    df.with_column(polars::prelude::Column::new(
        "cameras".into(),
        of_row(&|r| r.sensing.label().to_string()),
    ))?;
    df.with_column(polars::prelude::Column::new("split".into(), vec![config.split.label(); trials.len()]))?;
    ngdf::io::write_parquet(config.out.join("trials.parquet"), &mut df)?;
    let mut csv = Vec::new();
    polars::prelude::CsvWriter::new(&mut csv).finish(&mut df)?;
    ngdf::io::write_atomic(config.out.join("trials.csv"), &csv)?;
    Ok(())
}

fn main() -> anyhow::Result<()> {
    common::start();
    let Some(path) = common::config_path(
        "table2",
        "The paper's Table II and Table III: reach and grasp by every method, executed by the simulated Panda.",
        None,
    )?
    else {
        return Ok(());
    };
    let command = format!("cargo run --release --bin table2 -- {path}");
    let text = ngdf::io::read_toml_text(&path).with_context(|| format!("reading {path}"))?;
    let config: Config = ngdf::io::parse_toml(&text, &format!("config {path}"))?;
    let t1_text = ngdf::io::read_toml_text(&config.table1)
        .with_context(|| format!("reading Table I's config {}", config.table1.display()))?;
    let t1 = ngdf::pipeline::table1::Table1Config::from_toml(&t1_text, &config.table1.display().to_string())?;
    config.check(&path)?;
    let start = std::time::Instant::now();
    std::fs::create_dir_all(&config.out)?;
    // A journal is resumed only under the config that wrote it.
    let stored = config.out.join("config.toml");
    if config.out.join("trials.jsonl").is_file()
        && std::fs::read_to_string(&stored).ok().as_deref() != Some(text.as_str())
    {
        anyhow::bail!(
            "{}: its trials were made under another config than {path} (see {}): remove the folder or use another `out`",
            config.out.join("trials.jsonl").display(),
            stored.display()
        );
    }
    ngdf::io::write_atomic(&stored, text.as_bytes())?;
    let rec = ngdf::log::Recording::create(
        config.out.join("table2.rrd"),
        "ngdf-table2",
        "Table II: reach and grasp",
        &[("config", path.clone()), ("command", "table2".into())],
    )?;
    let (done, roots) = run_trials(&config, &t1, &rec)?;
    rec.finish(ngdf::log::plan::blueprint(&roots))?;
    let secs = start.elapsed().as_secs_f64();
    let md = markdown(&config, &rows(&config, &done), secs, &command);
    ngdf::io::write_atomic(config.out.join("table2.md"), md.as_bytes())?;
    write_trials(&config, &done)?;
    print!("\n{md}");
    println!("wrote {} (and trials.parquet, trials.csv, table2.rrd)", config.out.join("table2.md").display());
    Ok(())
}
