//! The paper's real-system protocol in simulation (its "Real Robot Reaching and Grasping
//! Evaluation"): objects never trained on, real meshes among them, each settled in a random
//! stable pose on a table, seen by four time-of-flight cameras, segmented out of the scene cloud,
//! and grasped by plans made from that cloud alone; the same trials through noise-free cameras
//! beside them, so that the cost of sensing is a column.
//!
//! `cargo run --release --bin realworld -- experiments/configs/realworld/realworld.toml`. The fields are
//! shape-conditioned (the pretrained encoder's latent of the segmented cloud), trained on
//! procedural objects only, with Table I's candidates, training sets and budget per sample, and
//! cached with the intra-category program's fields under Table I's cache. A killed run resumes:
//! every finished trial is a line of `out/trials.jsonl`, read back at the start. Results:
//! the config's `results` stem (`.md` and `.csv`), `out/realworld.rrd` (the first trial).

ngdf::use_mimalloc!();

mod common;

use std::path::{Path, PathBuf};

use anyhow::Context;
use ngdf::eval::Rate;
use ngdf::eval::reach::{FieldView, Method, Sensing};
use ngdf::eval::realworld::{RealWorldOptions, RealWorldTrial, TableWorld};
use ngdf::eval::split::Split;
use ngdf::grasps::Positives;
use ngdf::model::infer::field::FieldModel;
use ngdf::objects::Family;
use ngdf::objects::asset::ObjectAsset;
use ngdf::pipeline;
use ngdf::pipeline::shape_field::{self, FieldSpec};
use serde::{Deserialize, Serialize};

/// The experiment's parameters.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Config {
    /// Table I's config: candidates, training sets, network, budget per sample, cache.
    table1: PathBuf,
    /// The pretrained encoder's folder.
    encoder: PathBuf,
    /// Working folder (the trial journal, the recording).
    out: PathBuf,
    /// Results: `{results}.md` and `{results}.csv`.
    results: PathBuf,
    /// The split (`ngdf::eval::split`): its trial seed draws the drops, the noise and the
    /// segmentation; recorded in the results.
    split: Split,
    /// Trials per object, method and sensing condition.
    trials: usize,
    /// The sensing conditions.
    sensing: Vec<Sensing>,
    /// Methods on no field (O1, OMG: the mesh's labels, an oracle; B1-B4: the detector on the
    /// cloud).
    baselines: Vec<Method>,
    /// Methods on each field.
    field_methods: Vec<Method>,
    /// The fields: each trained per category on procedural objects.
    fields: Vec<FieldSpec>,
    /// The objects of the protocol.
    objects: Vec<ObjectSpec>,
    /// The protocol's settings.
    #[serde(default)]
    protocol: RealWorldOptions,
}

/// An object: a procedural family member or a mesh file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectSpec {
    /// A mesh file (OBJ or STL) ...
    #[serde(default)]
    mesh: Option<PathBuf>,
    /// ... in metres times this.
    #[serde(default = "one")]
    scale: f64,
    /// Its density (kg/m^3; absent: the protocol's 0.5 kg).
    #[serde(default)]
    density_kg_m3: Option<f64>,
    /// Or a procedural family ...
    #[serde(default)]
    family: Option<Family>,
    /// ... and seed.
    #[serde(default)]
    seed: Option<u64>,
    /// The category whose field grasps it (a procedural object's is its family).
    #[serde(default)]
    category: Option<Family>,
    /// The pose configurations it is placed in, one drawn per trial (the paper's Table of real
    /// object pose configurations: only those that permit a grasp); absent: dropped from a
    /// uniform random orientation, any pose.
    #[serde(default)]
    stable_poses: Vec<ngdf::sim::table::StableClass>,
}

fn one() -> f64 {
    1.0
}

impl ObjectSpec {
    fn category(&self) -> anyhow::Result<Family> {
        self.category
            .or(self.family.map(Family::category))
            .context("an object names neither a category nor a family")
    }

    fn asset(&self, cache: &Path) -> anyhow::Result<ObjectAsset> {
        match (&self.mesh, self.family, self.seed) {
            (Some(mesh), None, None) => {
                let name = ngdf::objects::import::asset_name(mesh).context("a mesh path has no file name")?;
                let options =
                    ngdf::objects::import::ImportOptions { scale: self.scale, ..Default::default() };
                let physics = match self.density_kg_m3 {
                    Some(d) => {
                        let (m, _) = ngdf::objects::import::import_mesh(mesh, &options)
                            .with_context(|| format!("object {}", mesh.display()))?;
                        ngdf::objects::mjcf::ObjectPhysics::from_density(d, m.signed_volume())?
                    }
                    None => Default::default(),
                };
                let (asset, _) =
                    pipeline::imported_object(&cache.join("realworld"), &name, mesh, &options, &physics)
                        .with_context(|| format!("object {}", mesh.display()))?;
                Ok(asset)
            }
            (None, Some(family), Some(seed)) => Ok(pipeline::object(cache, family, seed)?.0),
            _ => anyhow::bail!("an object is a `mesh` or a `family` with a `seed`, not both or neither"),
        }
    }
}

/// One row of a method on a field.
#[derive(Clone, Copy)]
struct Row<'a> {
    method: Method,
    field: Option<&'a str>,
}

impl Row<'_> {
    fn label(&self) -> String {
        let privileged = match self.method {
            Method::O1 | Method::Omg => " [oracle: the mesh's relabelled grasps, placed by the true pose]",
            _ => "",
        };
        match self.field {
            Some(f) => format!("{} [{f} field]", self.method.label()),
            None => format!("{}{privileged}", self.method.label()),
        }
    }

    fn key(&self) -> String {
        format!("{:?}:{}", self.method, self.field.unwrap_or(""))
    }
}

/// The seed of the pooled rates' bootstrap.
const BOOTSTRAP_SEED: u64 = 0;

/// A finished trial in the journal.
#[derive(Serialize, Deserialize)]
struct Entry {
    row: String,
    trial: RealWorldTrial,
}

/// A field's model per category, trained (or read from the cache).
fn train_field(
    t1: &pipeline::table1::Table1Config,
    config: &Config,
    spec: &FieldSpec,
    family: Family,
) -> anyhow::Result<FieldModel> {
    let dir = shape_field::category_field(t1, &config.encoder, spec, family, &mut |l| eprintln!("{l}"))?;
    Ok(FieldModel::load(&dir)?)
}

fn rate_cell(r: &Rate) -> String {
    format!("{:.2} [{:.2}, {:.2}] ({}/{})", r.rate, r.lo, r.hi, r.successes, r.n)
}

/// The results' markdown: the rates by method and sensing, then by object with the failure
/// stages, then timings and provenance.
fn markdown(config: &Config, rows: &[Row], done: &[Entry], secs: f64, command: &str) -> String {
    let mut md = String::from("# The real-system protocol in simulation\n\n");
    md.push_str(&format!(
        "Split: **{}**. Objects on a table in a stable pose (settled by MuJoCo), four time-of-flight cameras, the \
         table removed by RANSAC, outliers and DBSCAN; the planner sees the segmented cloud only (the field's input \
         and its collision grid). Clean success: lifted and held, the open hand never inside the object. {} trials \
         an object, method and sensing; a trial whose object never came to rest in its configuration is reported in \
         the `settle` column and left out of the rates (no method ran). 95% intervals: an object's, Wilson's; a rate \
         pooled over objects (all, and each category), at each end the wider of Wilson's over its trials and the \
         two-stage cluster bootstrap's (objects drawn with replacement, then trials within each; {} resamples, \
         seed {BOOTSTRAP_SEED}), since the trials of one object share its shape and are not independent; with \
         three objects a category's is coarse.\n\n",
        config.split.label(),
        config.trials,
        ngdf::eval::stats::BOOTSTRAP_RESAMPLES
    ));
    md.push_str("Objects and the pose configurations each trial draws one of: ");
    let objects: Vec<String> = config
        .objects
        .iter()
        .map(|o| {
            let name = o
                .mesh
                .as_ref()
                .map_or_else(|| format!("{:?} {:?}", o.family, o.seed), |m| m.display().to_string());
            let poses: Vec<&str> = o.stable_poses.iter().map(|c| c.label()).collect();
            format!("{name} ({})", if poses.is_empty() { "any".to_string() } else { poses.join(", ") })
        })
        .collect();
    md.push_str(&objects.join("; "));
    md.push_str(".\n\n");
    rates_table(&mut md, config, rows, done);
    md.push_str("\n## Per object (clean success), and where trials failed\n\n| object | category | method | sensing | clean | settle | segment | no goal | hand inside | not held | segmentation precision / recall |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    per_object_table(&mut md, config, rows, done);
    let mut plan: Vec<f64> = done.iter().map(|e| e.trial.plan_s).collect();
    plan.sort_by(f64::total_cmp);
    let mut sense: Vec<f64> = done.iter().map(|e| e.trial.sense_s).collect();
    sense.sort_by(f64::total_cmp);
    let median = |v: &[f64]| if v.is_empty() { f64::NAN } else { v[v.len() / 2] };
    md.push_str(&format!(
        "\nPlan time median {:.3} s; rendering, segmentation and collision grid median {:.3} s a trial.\n\n\
         Made by `{command}` at commit {} on {}, {secs:.0} s wall for this invocation (trials already in the journal are read back, not rerun: a run that resumed, or only rewrote this file, counts its own part).\n",
        median(&plan),
        median(&sense),
        ngdf::io::git_commit(),
        ngdf::io::cpu_model()
    ));
    md
}

/// The rates of every row under every sensing, over all objects and by category.
fn rates_table(md: &mut String, config: &Config, rows: &[Row], done: &[Entry]) {
    let mut categories: Vec<String> = done.iter().map(|e| e.trial.category.clone()).collect();
    categories.sort();
    categories.dedup();
    md.push_str("| method | sensing | all | ");
    md.push_str(&categories.join(" | "));
    md.push_str(" |\n|---|---|---|");
    md.push_str(&"---|".repeat(categories.len()));
    md.push('\n');
    // A trial whose object never came to rest in its configuration ran no method: it is
    // counted in the per-object table's `settle` column, not in a method's rate.
    // Pooled over objects: each object's trials a cluster of the bootstrap.
    let rate = |f: &dyn Fn(&Entry) -> bool| {
        let mut clusters: std::collections::BTreeMap<&str, (usize, usize)> = Default::default();
        for e in done.iter().filter(|e| e.trial.failure_stage != "settle" && f(e)) {
            let c = clusters.entry(e.trial.object.as_str()).or_default();
            c.0 += e.trial.clean_success as usize;
            c.1 += 1;
        }
        Rate::pooled(&clusters.into_values().collect::<Vec<_>>(), BOOTSTRAP_SEED)
    };
    for row in rows {
        let key = row.key();
        for &s in &config.sensing {
            let all = rate(&|e| e.row == key && e.trial.sensing == s);
            md.push_str(&format!("| {} | {} | {} |", row.label(), s.label(), rate_cell(&all)));
            for c in &categories {
                let r = rate(&|e| e.row == key && e.trial.sensing == s && &e.trial.category == c);
                md.push_str(&format!(" {} |", rate_cell(&r)));
            }
            md.push('\n');
        }
    }
}

/// Per object, row and sensing: the clean rate, the failures by stage and the segmentation's
/// mean precision and recall.
fn per_object_table(md: &mut String, config: &Config, rows: &[Row], done: &[Entry]) {
    let mut objects: Vec<(String, String)> =
        done.iter().map(|e| (e.trial.object.clone(), e.trial.category.clone())).collect();
    objects.dedup();
    objects.sort();
    objects.dedup();
    for (o, c) in &objects {
        for row in rows {
            for &s in &config.sensing {
                let of: Vec<&RealWorldTrial> = done
                    .iter()
                    .filter(|e| e.row == row.key() && &e.trial.object == o && e.trial.sensing == s)
                    .map(|e| &e.trial)
                    .collect();
                if of.is_empty() {
                    continue;
                }
                let stage = |st: &str| of.iter().filter(|t| t.failure_stage == st).count();
                let (p, r) = (
                    of.iter().map(|t| t.precision).sum::<f64>() / of.len() as f64,
                    of.iter().map(|t| t.recall).sum::<f64>() / of.len() as f64,
                );
                md.push_str(&format!(
                    "| {o} | {c} | {} | {} | {} | {} | {} | {} | {} | {} | {p:.3} / {r:.3} |\n",
                    row.label(),
                    s.label(),
                    rate_cell(&Rate::new(
                        of.iter().filter(|t| t.clean_success).count(),
                        of.iter().filter(|t| t.failure_stage != "settle").count()
                    )),
                    stage("settle"),
                    stage("segment"),
                    stage("no_goal"),
                    stage("hand_inside"),
                    stage("not_held"),
                ));
            }
        }
    }
}

/// The config read and checked, with Table I's.
fn read_config(path: &str) -> anyhow::Result<(Config, pipeline::table1::Table1Config)> {
    let text = ngdf::io::read_toml_text(path).with_context(|| format!("reading {path}"))?;
    let config: Config = ngdf::io::parse_toml(&text, &format!("config {path}"))?;
    let t1_text = ngdf::io::read_toml_text(&config.table1)
        .with_context(|| format!("reading Table I's config {}", config.table1.display()))?;
    let t1 = pipeline::table1::Table1Config::from_toml(&t1_text, &config.table1.display().to_string())?;
    config.protocol.check().with_context(|| format!("config {path}: [protocol]"))?;
    for f in &config.fields {
        f.check().with_context(|| format!("config {path}"))?;
    }
    if !(1..=1000).contains(&config.trials) {
        anyhow::bail!("config {path}: trials = {} is not in 1..=1000", config.trials);
    }
    if config.baselines.iter().any(|m| !m.uses_goal_set())
        || config.field_methods.iter().any(|m| m.uses_goal_set())
    {
        anyhow::bail!("config {path}: `baselines` take goal-set methods, `field_methods` field methods");
    }
    Ok((config, t1))
}

/// The run's state across objects: the journal and its finished trials, the fields trained so
/// far, and whether a trial has been recorded.
struct Run<'a> {
    path: &'a str,
    config: &'a Config,
    t1: &'a pipeline::table1::Table1Config,
    rows: Vec<Row<'a>>,
    journal: ngdf::io::journal::Journal,
    done: Vec<Entry>,
    models: std::collections::HashMap<(String, Family), FieldModel>,
    rrd: PathBuf,
    recorded: bool,
}

impl Run<'_> {
    fn is_done(&self, row: &Row, object: &str, s: Sensing, k: usize) -> bool {
        self.done.iter().any(|e| {
            e.row == row.key() && e.trial.object == object && e.trial.sensing == s && e.trial.trial == k
        })
    }

    /// The config's fields of `category`, trained or read from the cache, once a run.
    fn ensure_fields(&mut self, category: Family) -> anyhow::Result<()> {
        let config = self.config;
        for f in &config.fields {
            if let std::collections::hash_map::Entry::Vacant(slot) =
                self.models.entry((f.name.clone(), category))
            {
                slot.insert(train_field(self.t1, config, f, category)?);
            }
        }
        Ok(())
    }

    /// The object's relabelled positives when an oracle row (O1, OMG) needs them.
    fn known_grasps(&self, asset: &ObjectAsset) -> anyhow::Result<Vec<ngdf::geometry::Pose>> {
        let config = self.config;
        Ok(if config.baselines.iter().any(|m| matches!(m, Method::O1 | Method::Omg)) {
            let (table, _) = pipeline::grasps(
                &self.t1.cache,
                asset,
                &self.t1.candidate_options(),
                self.t1.seed,
                &mut |_, _| {},
            )?;
            table.positives(Positives::All)
        } else {
            Vec::new()
        })
    }

    /// Runs the trials of `spec` not yet in the journal, journalling each as it ends.
    fn object(&mut self, spec: &ObjectSpec) -> anyhow::Result<()> {
        let config = self.config;
        let category = spec.category()?;
        let asset = spec.asset(&self.t1.cache)?;
        let name = asset.manifest.name.clone();
        let pending: Vec<(Sensing, usize)> = config
            .sensing
            .iter()
            .flat_map(|&s| (0..config.trials).map(move |k| (s, k)))
            .filter(|&(s, k)| !self.rows.iter().all(|r| self.is_done(r, &name, s, k)))
            .collect();
        if pending.is_empty() {
            return Ok(());
        }
        self.ensure_fields(category)?;
        let known = self.known_grasps(&asset)?;
        let views: Vec<(Row, Option<FieldView>)> = self
            .rows
            .iter()
            .map(|r| (*r, r.field.map(|f| FieldView::Cloud(&self.models[&(f.to_string(), category)]))))
            .collect();
        let world = TableWorld::new(&asset, config.protocol)?.with_classes(&spec.stable_poses);
        let began = std::time::Instant::now();
        for (s, k) in pending {
            let methods: Vec<(Method, Option<&FieldView>)> =
                views.iter().map(|(r, v)| (r.method, v.as_ref())).collect();
            let group = world.trial_group(
                &category.to_string(),
                &methods,
                &known,
                s,
                config.split.trial_seed(),
                k,
            )?;
            if !self.recorded {
                let properties = [("config", self.path.to_string()), ("command", "realworld".into())];
                let title = format!("the real-system protocol: {name}, trial {k}");
                self.recorded =
                    ngdf::log::realworld::record_trial(&self.rrd, &world, &group, &title, &properties)?
                        .is_some();
            }
            for ((row, _), (trial, _)) in views.iter().zip(group.trials) {
                if self.is_done(row, &name, s, k) {
                    continue;
                }
                let entry = Entry { row: row.key(), trial };
                self.journal.append(&entry)?;
                self.done.push(entry);
            }
            eprintln!(
                "{name} ({category}) {} trial {}/{}: {:.0} s",
                s.label(),
                k + 1,
                config.trials,
                began.elapsed().as_secs_f64()
            );
        }
        Ok(())
    }
}

/// One CSV row per trial.
fn csv(done: &[Entry]) -> String {
    let mut csv = String::from(
        "object,category,method,field,sensing,trial,stable_pose,failed_drops,success,clean_success,failure_stage,plan_s,sense_s,precision,recall,object_points\n",
    );
    for e in done {
        let t = &e.trial;
        let field = e.row.split_once(':').map_or("", |(_, f)| f);
        csv.push_str(&format!(
            "{},{},{},{field},{:?},{},{},{},{},{},{},{:.4},{:.4},{:.4},{:.4},{}\n",
            t.object,
            t.category,
            t.method.name(),
            t.sensing,
            t.trial,
            t.stable_pose,
            t.failed_drops,
            t.success,
            t.clean_success,
            t.failure_stage,
            t.plan_s,
            t.sense_s,
            t.precision,
            t.recall,
            t.object_points
        ));
    }
    csv
}

fn main() -> anyhow::Result<()> {
    common::start();
    let Some(path) = common::config_path(
        "realworld",
        "The paper's real-system protocol in simulation: objects on a table, noisy cameras, segmentation.",
        None,
    )?
    else {
        return Ok(());
    };
    let path = &path;
    let (config, t1) = read_config(path)?;
    // Held-out discipline: no development run on a test object, no test run on a development one.
    for spec in &config.objects {
        let stem = spec.mesh.as_deref().and_then(|m| m.file_stem()).and_then(|s| s.to_str());
        config.split.check_object(stem, spec.seed).with_context(|| format!("config {path}"))?;
    }
    let start = std::time::Instant::now();
    std::fs::create_dir_all(&config.out)?;
    let (journal, done) = ngdf::io::journal::Journal::open::<Entry>(&config.out.join("trials.jsonl"))?;
    let mut rows: Vec<Row> = config.baselines.iter().map(|&method| Row { method, field: None }).collect();
    for f in &config.fields {
        rows.extend(config.field_methods.iter().map(|&method| Row { method, field: Some(f.name.as_str()) }));
    }
    let rrd = config.out.join("realworld.rrd");
    let recorded = rrd.is_file();
    let mut run = Run {
        path,
        config: &config,
        t1: &t1,
        rows,
        journal,
        done,
        models: Default::default(),
        rrd,
        recorded,
    };
    for spec in &config.objects {
        run.object(spec)?;
    }
    let command = format!("cargo run --release --bin realworld -- {path}");
    let md = markdown(&config, &run.rows, &run.done, start.elapsed().as_secs_f64(), &command);
    let stem = config.results.display().to_string();
    ngdf::io::write_atomic(format!("{stem}.md"), md.as_bytes())?;
    ngdf::io::write_atomic(format!("{stem}.csv"), csv(&run.done).as_bytes())?;
    println!("{md}");
    Ok(())
}
