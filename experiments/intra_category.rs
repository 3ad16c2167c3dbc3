//! The paper's intra-category result and one step beyond it: an NGDF over several objects of a
//! family, conditioned on the frozen pretrained encoder's latents (rotation augmentation and
//! random training views), evaluated on objects it never saw (nor did the encoder: held-out
//! seeds), by the level set (as Table I: clean and raw success over the held-out objects' views)
//! and by reach-and-grasp planning (as Table II: the NGDF method, seeded orientations, the
//! object's cloud from the planning rig); then one field over every family's training objects,
//! evaluated on the same held-out objects. A field's level set on one of its own training
//! objects is reported beside, to tell a field that did not learn from one that does not
//! generalise.
//!
//! `cargo run --release --bin intra_category -- experiments/configs/intra_category/intra_category.toml`. Budgets,
//! training sets and the level set come from Table I's config (its object seeds are replaced by
//! this config's); artifacts are cached under its cache folder. Results: the config's `out`
//! (results.csv, intra_category.md, and intra_category.rrd: each field's level-set paths on each
//! held-out object, its first view).

ngdf::use_mimalloc!();

mod common;

#[allow(dead_code)]
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use ngdf::dataset::TrainingSet;
use ngdf::eval::reach::{FieldView, Method, ReachOptions, ReachWorld, Sensing};
use ngdf::eval::split::Split;
use ngdf::eval::{Rate, evaluate_level_set};
use ngdf::grasps::Positives;
use ngdf::model::infer::field::FieldModel;
use ngdf::model::net::ngdf::PoseInput;
use ngdf::model::train::run::TrainingRun;
use ngdf::objects::Family;
use ngdf::objects::asset::ObjectAsset;
use ngdf::pipeline;
use serde::Deserialize;

/// The experiment's parameters.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Config {
    /// Table I's config: the candidates, training sets, network, training budget per sample and
    /// level set.
    table1: PathBuf,
    /// The pretrained encoder's folder.
    encoder: PathBuf,
    /// Results folder.
    out: PathBuf,
    /// The families, each with its own field.
    families: Vec<Family>,
    /// The training objects of each family (these seeds).
    train_objects: Vec<u64>,
    /// The held-out objects of each family (seeds the encoder was not pretrained on either),
    /// every one of `split`'s.
    held_out: Vec<u64>,
    /// The split (`ngdf::eval::split`) the held-out objects are of; its trial seed is the
    /// orientations' rotation seed.
    split: Split,
    /// Epochs and samples per epoch of each field (Table I's batch and schedule).
    epochs: usize,
    epoch_samples: usize,
    /// The fields' peak learning rate and warm-up steps (Table I's 1e-3 after 500 steps made a
    /// field over seven bottles collapse to one output in its first epoch).
    lr: f64,
    warmup_steps: u64,
    /// Which positives the fields learn.
    positives: Positives,
    /// Level set: the first this many views of each evaluated object's training set, Table
    /// I's `eval_queries` queries in each.
    eval_views: usize,
    /// Also one field over every family's training objects.
    all_families: bool,
    /// Views of each training set fused from the reach-and-grasp rig's four cameras, after Table
    /// I's single-camera views (`ViewOptions::fused_views`; absent: none, Table I's sets).
    #[serde(default)]
    fused_views: usize,
    /// How the fields see a pose; absent: Table I's config's choice.
    #[serde(default)]
    pose_input: Option<PoseInput>,
    /// Reach-and-grasp trials, of each of these methods (those that plan on the field; absent:
    /// the NGDF method alone).
    #[serde(default = "ngdf_method")]
    methods: Vec<Method>,
    /// Reach-and-grasp trials.
    reach: ReachOptions,
}

fn ngdf_method() -> Vec<Method> {
    vec![Method::Ngdf]
}

/// One field on one object.
struct Row {
    field: String,
    object: String,
    held_out: bool,
    levelset_clean: Rate,
    levelset_raw: Rate,
    /// Clean and raw reach-and-grasp success of each method (held-out objects only).
    reach: Vec<(Rate, Rate)>,
}

/// The object's asset and training set (Table I's spec), built or read from the cache.
fn object_set(
    t1: &ngdf::pipeline::table1::Table1Config,
    family: Family,
    seed: u64,
    positives: Positives,
    fused_views: usize,
) -> anyhow::Result<(ObjectAsset, TrainingSet, PathBuf)> {
    let (asset, _) = pipeline::object(&t1.cache, family, seed)?;
    let (table, _) = pipeline::grasps(&t1.cache, &asset, &t1.candidate_options(), t1.seed, &mut |_, _| {})?;
    let mut spec = t1.training_set_options(positives);
    spec.views.fused_views = fused_views;
    let (set, dir) = pipeline::dataset(&t1.cache, &asset, &table, &spec, &mut |_, _| {})?;
    Ok((asset, set, dir))
}

/// Clean and raw success of the level set over the first `views` views of `set`; view 0's paths
/// recorded under `root` when given.
fn level_set(
    model: &FieldModel,
    t1: &ngdf::pipeline::table1::Table1Config,
    asset: &ObjectAsset,
    set: &TrainingSet,
    views: usize,
    record: Option<(&ngdf::log::Recording, &str)>,
) -> anyhow::Result<(Rate, Rate)> {
    let (mut clean, mut raw, mut n) = (0, 0, 0);
    for view in 0..views.min(set.views.len()) {
        let (report, paths, object_pose) =
            evaluate_level_set(model, set, asset, t1.eval_queries, view, &t1.levelset_options())?;
        if let (0, Some((rec, root))) = (view, record) {
            let scene = ngdf::log::levelset::LevelSetScene {
                results: Some(&report.queries),
                summary: Some(report.markdown()),
                ..ngdf::log::levelset::LevelSetScene::new(
                    &asset.mesh,
                    object_pose,
                    &set.views[view].1,
                    &paths,
                )
            };
            ngdf::log::levelset::log_run(rec.stream(), root, &scene)?;
        }
        clean += report.clean_success.successes;
        raw += report.success.successes;
        n += report.success.n;
    }
    Ok((Rate::new(clean, n), Rate::new(raw, n)))
}

/// Clean and raw reach-and-grasp success of each method, the trial world built once.
fn reach(
    model: &FieldModel,
    asset: &ObjectAsset,
    methods: &[Method],
    options: ReachOptions,
) -> anyhow::Result<Vec<(Rate, Rate)>> {
    let view = FieldView::of(model, None)?;
    let world = ReachWorld::new(asset, options)?;
    Ok(methods
        .iter()
        .map(|&m| world.rates(m, Some(&view), &[], Sensing::Clean))
        .collect::<ngdf::Result<_>>()?)
}

/// An object's asset, its training set and the set's folder, with its family.
type ObjectSet = (Family, ObjectAsset, TrainingSet, PathBuf);

/// The config read and checked: the experiment's, Table I's, the encoder's report and the
/// fields' training.
struct Setup {
    path: String,
    config: Config,
    t1: ngdf::pipeline::table1::Table1Config,
    encoder: ngdf::model::pretrain::artifact::PretrainReport,
    pose_input: PoseInput,
    train: ngdf::model::train::config::TrainOptions,
}

impl Setup {
    fn read(path: String) -> anyhow::Result<Self> {
        let text = ngdf::io::read_toml_text(&path).with_context(|| format!("reading {path}"))?;
        let mut config: Config = ngdf::io::parse_toml(&text, &format!("config {path}"))?;
        let t1_text = ngdf::io::read_toml_text(&config.table1)
            .with_context(|| format!("reading Table I's config {}", config.table1.display()))?;
        let t1 =
            ngdf::pipeline::table1::Table1Config::from_toml(&t1_text, &config.table1.display().to_string())?;
        config.reach.check().with_context(|| format!("config {path}: reach"))?;
        let pose_input = config.pose_input.unwrap_or(t1.pose_input);
        config.check(&path)?;
        config.reach.rotation_seed = config.split.trial_seed();
        let encoder: ngdf::model::pretrain::artifact::PretrainReport =
            ngdf::io::artifact::read_manifest(&config.encoder)
                .with_context(|| format!("the encoder {}", config.encoder.display()))?;
        if let Some(s) = config.held_out.iter().find(|&&s| (s as usize) < encoder.config.train_shapes) {
            anyhow::bail!(
                "config {path}: held-out seed {s} is one of the encoder's {} pretraining shapes",
                encoder.config.train_shapes
            );
        }
        let train = ngdf::pipeline::table1::Table1Config {
            epochs: config.epochs,
            epoch_samples: config.epoch_samples,
            lr: config.lr,
            warmup_steps: config.warmup_steps,
            ..t1.clone()
        }
        .train_options(t1.train_seeds()[0]);
        train.check()?;
        Ok(Self { path, config, t1, encoder, pose_input, train })
    }

    /// Every training and every held-out object's set, built or read from the cache.
    fn object_sets(&self) -> anyhow::Result<(Vec<ObjectSet>, Vec<ObjectSet>)> {
        let c = &self.config;
        let (mut train_sets, mut held_sets) = (Vec::new(), Vec::new());
        for &family in &c.families {
            for (seeds, into) in [(&c.train_objects, &mut train_sets), (&c.held_out, &mut held_sets)] {
                for &seed in seeds {
                    let began = std::time::Instant::now();
                    let (asset, set, dir) = object_set(&self.t1, family, seed, c.positives, c.fused_views)?;
                    eprintln!(
                        "{}: training set ready ({:.0} s)",
                        asset.manifest.name,
                        began.elapsed().as_secs_f64()
                    );
                    into.push((family, asset, set, dir));
                }
            }
        }
        Ok((train_sets, held_sets))
    }

    /// The fields: one per family, and one over all when asked.
    fn fields(&self) -> Vec<(String, Vec<Family>)> {
        let c = &self.config;
        let mut fields: Vec<(String, Vec<Family>)> =
            c.families.iter().map(|f| (format!("{f}s"), vec![*f])).collect();
        if c.all_families && c.families.len() > 1 {
            fields.push(("all families".into(), c.families.clone()));
        }
        fields
    }

    /// The field `name` over `families`' training objects, trained or read from the cache.
    fn field(&self, name: &str, families: &[Family], train_sets: &[ObjectSet]) -> anyhow::Result<FieldModel> {
        let (c, t1) = (&self.config, &self.t1);
        let began = std::time::Instant::now();
        let sets: Vec<(&Path, &TrainingSet)> = train_sets
            .iter()
            .filter(|(f, ..)| families.contains(f))
            .map(|(_, _, set, dir)| (dir.as_path(), set))
            .collect();
        let slug = name.replace(' ', "_");
        let run = TrainingRun {
            encoder: Some(c.encoder.clone()),
            layers: t1.layers,
            hidden: t1.hidden,
            pose_input: self.pose_input,
            config: self.train,
        };
        let model_dir =
            pipeline::shape_model(&t1.cache, &format!("shape_{slug}"), &sets, &run, &mut |_, _| {})?;
        eprintln!(
            "field {name}: {} objects, trained or read in {:.0} s",
            sets.len(),
            began.elapsed().as_secs_f64()
        );
        Ok(FieldModel::load(&model_dir)?)
    }

    /// Trains (or reads) the field `name` over `families`' training objects and scores it on
    /// one of its own training objects a family and on every held-out one; the held-out
    /// objects' level-set roots are pushed onto `roots`.
    fn field_rows(
        &self,
        (name, families): &(String, Vec<Family>),
        (train_sets, held_sets): (&[ObjectSet], &[ObjectSet]),
        rec: &ngdf::log::Recording,
        roots: &mut Vec<String>,
    ) -> anyhow::Result<Vec<Row>> {
        let (c, t1) = (&self.config, &self.t1);
        let model = self.field(name, families, train_sets)?;
        let slug = name.replace(' ', "_");
        // One of its training objects (the first of each family), then the held-out ones.
        let mut own: Vec<&ObjectSet> = Vec::new();
        for o in train_sets.iter().filter(|(f, ..)| families.contains(f)) {
            if !own.iter().any(|w| w.0 == o.0) {
                own.push(o);
            }
        }
        let held: Vec<&ObjectSet> = held_sets.iter().filter(|(f, ..)| families.contains(f)).collect();
        let mut rows = Vec::new();
        for (held_out, objects) in [(false, own), (true, held)] {
            for (_, asset, set, _) in objects {
                let began = std::time::Instant::now();
                let root = format!("{}/{}_{}", ngdf::log::paths::WORLD, slug, asset.manifest.name);
                let record = held_out.then_some((rec, root.as_str()));
                let (levelset_clean, levelset_raw) = level_set(&model, t1, asset, set, c.eval_views, record)?;
                if held_out {
                    roots.push(root.clone());
                }
                let reach_rates =
                    if held_out { reach(&model, asset, &c.methods, c.reach)? } else { Vec::new() };
                eprintln!(
                    "field {name} on {}{}: level set clean {levelset_clean}{} ({:.0} s)",
                    asset.manifest.name,
                    if held_out { " (held out)" } else { " (trained on)" },
                    c.methods
                        .iter()
                        .zip(&reach_rates)
                        .map(|(m, (c, _))| format!(", reach clean {c} ({})", m.label()))
                        .collect::<String>(),
                    began.elapsed().as_secs_f64()
                );
                rows.push(Row {
                    field: name.clone(),
                    object: asset.manifest.name.clone(),
                    held_out,
                    levelset_clean,
                    levelset_raw,
                    reach: reach_rates,
                });
            }
        }
        Ok(rows)
    }
}

impl Config {
    /// The lists non-empty and consistent: no method that does not plan on the field, none
    /// twice, no held-out object trained on.
    fn check(&self, path: &str) -> anyhow::Result<()> {
        if self.families.is_empty() || self.train_objects.is_empty() || self.held_out.is_empty() {
            anyhow::bail!("config {path}: families, train_objects and held_out must each list at least one");
        }
        if self.methods.is_empty() {
            anyhow::bail!("config {path}: methods lists none");
        }
        if let Some(m) = self.methods.iter().find(|m| m.uses_goal_set()) {
            anyhow::bail!("config {path}: method {} does not plan on the field", m.label());
        }
        if let Some((i, m)) = self.methods.iter().enumerate().find(|(i, m)| self.methods[..*i].contains(m)) {
            anyhow::bail!("config {path}: method {} is listed twice (at {i})", m.label());
        }
        if let Some(s) = self.held_out.iter().find(|s| self.train_objects.contains(s)) {
            anyhow::bail!("config {path}: held-out object seed {s} is also a training object");
        }
        if let Some(s) = self.held_out.iter().find(|&&s| !self.split.holds_object(s)) {
            anyhow::bail!(
                "config {path}: held-out object seed {s} is not of the {} split (its objects: {:?}...)",
                self.split.label(),
                self.split.held_out_objects(3)
            );
        }
        let (given, own) = (self.reach.rotation_seed, self.split.trial_seed());
        if given != 0 && given != own {
            anyhow::bail!(
                "config {path}: [reach] rotation_seed = {given} is the split's to choose ({own} for {})",
                self.split.label()
            );
        }
        Ok(())
    }
}

fn main() -> anyhow::Result<()> {
    common::start();
    let Some(path) = common::config_path(
        "intra_category",
        "Shape-conditioned fields on held-out objects: level sets and reach and grasp.",
        None,
    )?
    else {
        return Ok(());
    };
    let setup = Setup::read(path.clone())?;
    let start = std::time::Instant::now();
    let (train_sets, held_sets) = setup.object_sets()?;
    let rec = ngdf::log::Recording::create(
        setup.config.out.join("intra_category.rrd"),
        "ngdf-intra-category",
        "shape-conditioned fields on held-out objects: level sets",
        &[("config", path.clone()), ("command", "intra_category".into())],
    )?;
    let (mut rows, mut roots) = (Vec::new(), Vec::new());
    for field in &setup.fields() {
        rows.extend(setup.field_rows(field, (&train_sets, &held_sets), &rec, &mut roots)?);
    }
    rec.finish(ngdf::log::levelset::blueprint(&roots))?;
    let (mut md, csv) = tables(&setup, &rows);
    let command = format!("cargo run --release --bin intra_category -- {path}");
    let _ = writeln!(md, "\n{}", ngdf::io::made_by(&command, start.elapsed().as_secs_f64()));
    std::fs::create_dir_all(&setup.config.out)?;
    ngdf::io::write_atomic(setup.config.out.join("results.csv"), csv.as_bytes())?;
    ngdf::io::write_atomic(setup.config.out.join("intra_category.md"), md.as_bytes())?;
    println!("{md}");
    Ok(())
}

/// The results' title and the paragraph that says how every field was made and measured.
fn preamble(setup: &Setup) -> String {
    let Setup { path, config, t1, encoder, pose_input, .. } = setup;
    let mut md = String::new();
    let _ = writeln!(md, "# Shape-conditioned fields: intra-category and all families\n");
    let _ = writeln!(
        md,
        "`cargo run --release --bin intra_category -- {path}`. Each field: an NGDF ({} x {}, the pose given as {}) over the training \
         objects' sets ({} positives), conditioned on the frozen encoder `{}` (its held-out IoU in \
         `{}.md`), each set's {} single-camera views and {} fused from the reach-and-grasp rig's four cameras, 70 % of samples turned by a random rotation, {} epochs of {} samples, lr {:e} after {} warm-up steps \
         (decayed by half a cosine as Table I's). \
         Training objects: seeds {:?} of each family; held out: seeds {:?} of the {} split, its orientations' rotation seed {} (the encoder trained on seeds 0-{}). \
         Level set: {} views x {} queries of each object (clean: the open hand does not start inside the object). \
         Reach and grasp: {} orientations of each method (the paper's intra-category result, its NGDF method: 0.63).\n",
        t1.layers,
        t1.hidden,
        pose_input.describe(),
        config.positives.name(),
        config.encoder.display(),
        config.encoder.display(),
        t1.views,
        config.fused_views,
        config.epochs,
        config.epoch_samples,
        config.lr,
        config.warmup_steps,
        config.train_objects,
        config.held_out,
        config.split.label(),
        config.split.trial_seed(),
        encoder.config.train_shapes.saturating_sub(1),
        config.eval_views,
        t1.eval_queries,
        config.reach.orientations
    );
    md
}

/// The results' markdown (without its wall-time line) and CSV.
fn tables(setup: &Setup, rows: &[Row]) -> (String, String) {
    let config = &setup.config;
    let mut md = preamble(setup);
    let mut header = String::from("| field | object | | level set: clean success (95% CI) | raw |");
    let mut csv = String::from(
        "field,object,split,held_out,n,levelset_clean,levelset_clean_lo,levelset_clean_hi,levelset_raw",
    );
    for m in &config.methods {
        let _ = write!(header, " reach and grasp, {}: clean success (95% CI) | raw |", m.label());
        let slug = m.name();
        let _ = write!(csv, ",{slug}_n,{slug}_clean,{slug}_clean_lo,{slug}_clean_hi,{slug}_raw");
    }
    csv.push('\n');
    let _ = writeln!(md, "{header}");
    let _ = writeln!(md, "|---|---|---|---|---|{}", "---|---|".repeat(config.methods.len()));
    for r in rows {
        let _ = write!(
            md,
            "| {} | {} | {} | {} | {:.2} |",
            r.field,
            r.object,
            if r.held_out { "held out" } else { "trained on" },
            r.levelset_clean,
            r.levelset_raw.rate,
        );
        let _ = write!(
            csv,
            "{},{},{},{},{},{},{},{},{}",
            r.field,
            r.object,
            config.split.label(),
            r.held_out,
            r.levelset_clean.n,
            r.levelset_clean.rate,
            r.levelset_clean.lo,
            r.levelset_clean.hi,
            r.levelset_raw.rate,
        );
        for k in 0..config.methods.len() {
            match r.reach.get(k) {
                Some((c, raw)) => {
                    let _ = write!(md, " {c} | {:.2} |", raw.rate);
                    let _ = write!(csv, ",{},{},{},{},{}", c.n, c.rate, c.lo, c.hi, raw.rate);
                }
                None => {
                    md.push_str("  |  |");
                    csv.push_str(",0,NaN,NaN,NaN,NaN");
                }
            }
        }
        md.push('\n');
        csv.push('\n');
    }
    (md, csv)
}
