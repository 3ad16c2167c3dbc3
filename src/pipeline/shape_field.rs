//! A shape-conditioned field of a category (the pretrained encoder's latent of the trial's
//! cloud), trained on procedural objects with Table I's candidates, training sets and budget per
//! sample: what the `table2`, `realworld` and `intra_category` programs plan with. Cached under
//! Table I's cache by [`super::shape_model`]; an interrupted training resumes.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::table1;
use crate::Result;
use crate::dataset::TrainingSet;
use crate::grasps::Positives;
use crate::model::net::ngdf::PoseInput;
use crate::model::train::run::TrainingRun;
use crate::objects::Family;

/// A shape-conditioned field per category, trained on these procedural seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldSpec {
    /// Its name in the tables.
    pub name: String,
    /// Training objects of each category (procedural seeds of the category's family).
    pub train_objects: Vec<u64>,
    /// Training objects of other families, each joining the field of its family's category
    /// (`{ family = "flat_bottle", seed = 0 }` trains the bottle field on a flat bottle too),
    /// after the `train_objects`.
    #[serde(default)]
    pub more_objects: Vec<TrainObject>,
    /// Epochs and samples per epoch.
    pub epochs: usize,
    /// Samples per epoch.
    pub epoch_samples: usize,
    /// Peak learning rate.
    pub lr: f64,
    /// Warm-up steps.
    pub warmup_steps: u64,
    /// Positives learned.
    pub positives: Positives,
    /// Fused four-camera views of each training set (after Table I's single views).
    #[serde(default)]
    pub fused_views: usize,
    /// Fused views of the object resting as on a table, after those
    /// ([`crate::dataset::views::ViewOptions::resting_views`]).
    #[serde(default)]
    pub resting_views: usize,
    /// Fused views through a noisy trial's cameras, after those
    /// ([`crate::dataset::views::ViewOptions::tof_views`]).
    #[serde(default)]
    pub tof_views: usize,
    /// How the field sees a pose; absent: Table I's.
    #[serde(default)]
    pub pose_input: Option<PoseInput>,
}

/// A procedural training object of any family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainObject {
    /// Its family.
    pub family: Family,
    /// Its seed.
    pub seed: u64,
}

impl FieldSpec {
    /// The training objects of `category`'s field, in training order.
    pub fn objects_of(&self, category: Family) -> Vec<TrainObject> {
        let own = self.train_objects.iter().map(|&seed| TrainObject { family: category, seed });
        let more = self.more_objects.iter().filter(|o| o.family.category() == category).copied();
        own.chain(more).collect()
    }

    /// Every training seed is a training seed ([`crate::eval::split::TRAINING_SEEDS`]), so no
    /// split's held-out object is trained on.
    pub fn check(&self) -> Result<()> {
        let mut seeds = self.train_objects.iter().chain(self.more_objects.iter().map(|o| &o.seed));
        if let Some(s) = seeds.find(|&&s| !crate::eval::split::TRAINING_SEEDS.contains(&s)) {
            return Err(crate::Error::invalid(
                format!("field {}", self.name),
                format!(
                    "trains on seed {s}, outside the training seeds {:?} (held-out objects are never trained on)",
                    crate::eval::split::TRAINING_SEEDS
                ),
            ));
        }
        Ok(())
    }
}

/// The cache name of a field over `train_objects` of `family` (the intra-category program's
/// name, so that the programs share it).
pub fn field_name(family: Family, train_objects: &[u64]) -> String {
    match train_objects {
        [one] => format!("shape_{family}_{one}"),
        _ => format!("shape_{family}s"),
    }
}

/// The folder of `spec`'s field for `family`, trained on `encoder` (a pretrained encoder's
/// folder) or read from the cache; `on_line` gets a progress line every half minute (step, loss,
/// the time left at this run's pace) and one when it is ready.
pub fn category_field(
    t1: &table1::Table1Config,
    encoder: &Path,
    spec: &FieldSpec,
    family: Family,
    on_line: &mut dyn FnMut(String),
) -> Result<PathBuf> {
    spec.check()?;
    let mut sets: Vec<(PathBuf, TrainingSet)> = Vec::new();
    let began = std::time::Instant::now();
    let objects = spec.objects_of(family);
    for (i, o) in objects.iter().enumerate() {
        let (asset, _) = super::object(&t1.cache, o.family, o.seed)?;
        let (table, _) = super::grasps(&t1.cache, &asset, &t1.candidate_options(), t1.seed, &mut |_, _| {})?;
        let mut tspec = t1.training_set_options(spec.positives);
        tspec.views.fused_views = spec.fused_views;
        tspec.views.resting_views = spec.resting_views;
        tspec.views.tof_views = spec.tof_views;
        let (set, dir) = super::dataset(&t1.cache, &asset, &table, &tspec, &mut |_, _| {})?;
        sets.push((dir, set));
        // A line per training object: building a new one's grasps and set takes about a minute.
        on_line(format!(
            "field {} for {family}s: training object {}/{} ({}_{}) labelled and rendered, {:.0} s",
            spec.name,
            i + 1,
            objects.len(),
            o.family,
            o.seed,
            began.elapsed().as_secs_f64()
        ));
    }
    let train = table1::Table1Config {
        epochs: spec.epochs,
        epoch_samples: spec.epoch_samples,
        lr: spec.lr,
        warmup_steps: spec.warmup_steps,
        ..t1.clone()
    }
    .train_options(t1.train_seeds()[0]);
    train.check()?;
    let run = TrainingRun {
        encoder: Some(encoder.to_path_buf()),
        layers: t1.layers,
        hidden: t1.hidden,
        pose_input: spec.pose_input.unwrap_or(t1.pose_input),
        config: train,
    };
    let refs: Vec<(&Path, &TrainingSet)> = sets.iter().map(|(d, s)| (d.as_path(), s)).collect();
    let total = (spec.epochs * spec.epoch_samples / t1.batch.max(1)) as u64;
    let mut lines = super::ProgressLines::new();
    let mut on_step = |step: u64, loss: f64| {
        if let Some((s, left)) = lines.due(step, total) {
            on_line(format!(
                "field {} for {family}s: step {step}/{total}, loss {loss:.4}, {s:.0} s, about {left:.0} s left",
                spec.name
            ));
        }
    };
    // Of several families: the name only names it; the key holds its training sets.
    let name = if objects.len() > spec.train_objects.len() {
        format!("shape_{family}s_mixed")
    } else {
        field_name(family, &spec.train_objects)
    };
    let dir = super::shape_model(&t1.cache, &name, &refs, &run, &mut on_step)?;
    on_line(format!("field {} for {family}s: ready in {:.0} s", spec.name, lines.seconds()));
    Ok(dir)
}
