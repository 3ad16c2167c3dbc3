//! Pretraining the shape encoder on occupancy: from a partial cloud of an object, predict
//! whether points of space are inside it. The procedural families' analytic signed distances
//! make the labels exact. The decoder sees only rotation-invariant features of the latent and
//! the point (the point's dot products with every latent vector, each latent vector's dot
//! product with a learned mix of them, the point's squared norm), as the vector-neuron
//! occupancy network does, so the predicted occupancy turns with the cloud.
//!
//! The recipe is docs/encoder.md's (section 6), whose reasons are kept at each step: clouds as the
//! rig sees them (each camera's view and the four fused, all farthest-point sampled to the same
//! count, the count every later use encodes), queries that carry signal (a third uniform in the
//! padded box, two thirds near the surface at two noise levels), the originals' zeroed residual
//! branches, a warm-up, a cosine decay and gradient clipping; the IoU as the literature measures
//! it (box-uniform points, p > 0.5 and p > 0.2) per family, for single views and fused views,
//! next to the entropy of the base rate (what a shape-blind decoder reaches). A run writes its
//! state at every evaluation and a killed one resumes where that left it.

use std::path::Path;

use candle_core::{Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::geometry::random::{Stream, stream_rng};
use crate::model::candle_err;
use crate::model::named_vars;
use crate::model::net::decoder::*;
use crate::model::net::encoder::VnEncoder;
use crate::model::net::init::{seeded_init, seeded_init_kaiming};
use crate::model::net::vn::DTYPE;
use crate::model::optim::LrSchedule;
use crate::model::optim::{Adam, AdamOptions};
use crate::model::pretrain::artifact::{IouRow, LossRow, PretrainConfig, PretrainReport, PretrainedEncoder};
use crate::model::pretrain::data::*;
use crate::model::tensors::{load_tensors, save_tensors};
use crate::{Error, Result};

/// An encoder and an occupancy decoder being fitted, and the device they live on.
struct Occupancy {
    varmap: VarMap,
    encoder: VnEncoder,
    decoder: OccupancyDecoder,
    device: Device,
    points: usize,
    k: usize,
    /// SHA-256 of the warm start's encoder (empty: from the seed).
    init_sha256: String,
}

/// Sets every variable whose name ends with `suffix` to zero.
fn zero_vars(varmap: &VarMap, suffix: &str) -> Result<()> {
    for (name, var) in named_vars(varmap).into_iter().filter(|(n, _)| n.ends_with(suffix)) {
        var.set(&var.zeros_like().map_err(candle_err(&name))?).map_err(candle_err(&name))?;
    }
    Ok(())
}

impl Occupancy {
    /// Fresh networks initialised from the seed: Kaiming bounds in the encoder, PyTorch's in the
    /// decoder, every residual block's second layer zero (both originals), and the encoder's
    /// last layer scaled so that the latent vectors of `first` have unit RMS length.
    fn new(config: &PretrainConfig, first: &[&OccCloud]) -> Result<Self> {
        let device = crate::model::default_device()?;
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DTYPE, &device);
        let encoder = VnEncoder::new(config.encoder, vb.pp("encoder"))?;
        let latent = config.encoder.latent;
        let decoder = OccupancyDecoder::new(
            latent,
            config.decoder_hidden,
            config.decoder_blocks,
            config.sdf_head(),
            vb.pp("decoder"),
        )?;
        seeded_init(&varmap, "decoder.", config.seed)?;
        seeded_init_kaiming(&varmap, "encoder.", config.seed)?;
        zero_vars(&varmap, ".fc_1.weight")?;
        zero_vars(&varmap, ".fc_1.bias")?;
        let mut nets = Occupancy {
            varmap,
            encoder,
            decoder,
            device,
            points: config.points,
            k: config.encoder.k,
            init_sha256: String::new(),
        };
        if let Some(init) = &config.init {
            nets.init_sha256 = nets.warm_start(config, Path::new(init))?;
            return Ok(nets);
        }
        let z = nets.latents(first)?;
        let rms = z
            .sqr()
            .and_then(|s| s.mean_all())
            .and_then(|s| s.to_scalar::<f32>())
            .map_err(candle_err("latent"))?;
        let rms = (3.0 * rms as f64).sqrt();
        if !(rms.is_finite() && rms > 0.0) {
            return Err(Error::invalid(
                "pretraining initialisation",
                format!("the latent's RMS length is {rms}"),
            ));
        }
        for (name, var) in named_vars(&nets.varmap).into_iter().filter(|(n, _)| n == "encoder.fc_c.weight") {
            var.set(&(var.as_tensor() / rms).map_err(candle_err(&name))?).map_err(candle_err(&name))?;
        }
        Ok(nets)
    }

    /// Sets both networks to the pretrained encoder's and decoder's in `init` (of the same
    /// architecture as `config`'s, their files verified against its manifest); returns the encoder's
    /// SHA-256.
    fn warm_start(&self, config: &PretrainConfig, init: &Path) -> Result<String> {
        let what = format!("pretraining config init {}", init.display());
        let report: PretrainReport = crate::io::artifact::read_manifest(init)?;
        let c = &report.config;
        if c.encoder != config.encoder
            || c.decoder_hidden != config.decoder_hidden
            || c.decoder_blocks != config.decoder_blocks
            || c.sdf_head() != config.sdf_head()
        {
            return Err(Error::invalid(
                what,
                format!(
                    "is an encoder of another architecture (encoder {:?}, decoder {} x {}{}) than the \
                     config's (encoder {:?}, decoder {} x {}{})",
                    c.encoder,
                    c.decoder_blocks,
                    c.decoder_hidden,
                    if c.sdf_head() { " with a distance head" } else { "" },
                    config.encoder,
                    config.decoder_blocks,
                    config.decoder_hidden,
                    if config.sdf_head() { " with a distance head" } else { "" },
                ),
            ));
        }
        if report.decoder_sha256.is_empty() {
            return Err(Error::invalid(what, "keeps no decoder to start from (pretrain it again)"));
        }
        let mut tensors = std::collections::HashMap::new();
        // read_manifest checked both files against their hashes.
        for file in ["encoder.safetensors", "decoder.safetensors"] {
            tensors.extend(load_tensors(init.join(file), &self.device)?);
        }
        for (name, var) in named_vars(&self.varmap) {
            let value =
                tensors.get(&name).ok_or_else(|| Error::invalid(what.clone(), format!("has no {name}")))?;
            var.set(value).map_err(candle_err(&name))?;
        }
        Ok(report.sha256)
    }

    /// Latents `(clouds, c, 3)`.
    fn latents(&self, clouds: &[&OccCloud]) -> Result<Tensor> {
        let (n, k) = (self.points, self.k);
        let edges: Vec<f32> = clouds.iter().flat_map(|c| c.edges.iter().copied()).collect();
        let edges = Tensor::from_vec(edges, (clouds.len(), 3, 3, n * k), &self.device)
            .map_err(candle_err("edges"))?;
        self.encoder.forward_edges(&edges).map_err(candle_err("encoder"))
    }

    /// Logits and labels of the queries `picks` of each cloud, for their latents; with the
    /// decoder's second head, its predicted and true clamped signed distances too.
    fn decode(&self, latent: &Tensor, clouds: &[&OccCloud], picks: &[Vec<usize>]) -> Result<Decoded> {
        let (b, t) = (clouds.len(), picks[0].len());
        let tensor = |values: Vec<f32>, what: &str, shape: &[usize]| {
            Tensor::from_vec(values, shape, &self.device).map_err(candle_err(what))
        };
        let pick = |of: &dyn Fn(&OccCloud, usize) -> f32| -> Vec<f32> {
            clouds.iter().zip(picks).flat_map(|(c, p)| p.iter().map(move |&i| of(c, i))).collect()
        };
        let pts: Vec<f32> =
            clouds.iter().zip(picks).flat_map(|(c, p)| p.iter().flat_map(|&i| c.points[i])).collect();
        let pts = tensor(pts, "points", &[b, t, 3])?;
        let labels = tensor(pick(&|c, i| c.inside[i]), "labels", &[b, t])?;
        let (logits, sdf) = self.decoder.forward_with_sdf(latent, &pts).map_err(candle_err("decoder"))?;
        let sdf = match sdf {
            Some(predicted) => Some((predicted, tensor(pick(&|c, i| c.sdf[i]), "distances", &[b, t])?)),
            None => None,
        };
        Ok(Decoded { logits, labels, sdf })
    }

    /// The IoU rows of `clouds` at `step`: per family and kind of cloud.
    fn evaluate(&self, clouds: &[OccCloud], step: usize) -> Result<Vec<IouRow>> {
        let mut rows = Vec::new();
        let logit_020 = (0.2f64 / 0.8).ln() as f32;
        for (f, family) in FAMILIES.iter().enumerate() {
            for fused in [false, true] {
                let these: Vec<&OccCloud> =
                    clouds.iter().filter(|c| c.family == f && c.fused == fused).collect();
                if these.is_empty() {
                    continue;
                }
                let (mut iou5, mut iou2, mut bce, mut positives, mut count) = (0.0, 0.0, 0.0, 0.0, 0usize);
                let mut grams: Vec<Vec<f64>> = Vec::new();
                for c in &these {
                    let latent = self.latents(&[c])?;
                    let z: Vec<Vec<f32>> =
                        latent.squeeze(0).and_then(|t| t.to_vec2()).map_err(candle_err("latent"))?;
                    grams.push(
                        z.iter()
                            .flat_map(|a| {
                                z.iter().map(move |b| (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) as f64)
                            })
                            .collect(),
                    );
                    let (mut i5, mut u5, mut i2, mut u2) = (0usize, 0usize, 0usize, 0usize);
                    for chunk in (0..c.points.len()).collect::<Vec<_>>().chunks(4096) {
                        let Decoded { logits, labels: lab, .. } =
                            self.decode(&latent, &[c], &[chunk.to_vec()])?;
                        let loss = bce_with_logits(&logits, &lab).and_then(|l| l.to_scalar::<f32>());
                        bce += loss.map_err(candle_err("evaluation loss"))? as f64 * chunk.len() as f64;
                        let l: Vec<f32> =
                            logits.flatten_all().and_then(|t| t.to_vec1()).map_err(candle_err("logits"))?;
                        for (&x, &i) in l.iter().zip(chunk) {
                            let truth = c.inside[i] > 0.5;
                            positives += f64::from(c.inside[i]);
                            i5 += usize::from(x > 0.0 && truth);
                            u5 += usize::from(x > 0.0 || truth);
                            i2 += usize::from(x > logit_020 && truth);
                            u2 += usize::from(x > logit_020 || truth);
                        }
                        count += chunk.len();
                    }
                    let ratio = |i: usize, u: usize| if u == 0 { 1.0 } else { i as f64 / u as f64 };
                    iou5 += ratio(i5, u5);
                    iou2 += ratio(i2, u2);
                }
                let n = these.len() as f64;
                let mean: Vec<f64> =
                    (0..grams[0].len()).map(|j| grams.iter().map(|g| g[j]).sum::<f64>() / n).collect();
                let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
                let spread = grams
                    .iter()
                    .map(|g| norm(&g.iter().zip(&mean).map(|(a, b)| a - b).collect::<Vec<_>>()))
                    .sum::<f64>()
                    / n
                    / norm(&mean).max(1e-12);
                rows.push(IouRow {
                    step,
                    family: family.to_string(),
                    views: if fused { "four" } else { "single" }.into(),
                    clouds: these.len(),
                    iou_050: iou5 / n,
                    iou_020: iou2 / n,
                    bce: bce / count as f64,
                    base_rate_bce: base_rate_entropy(positives / count as f64),
                    latent_spread: spread,
                });
            }
        }
        Ok(rows)
    }
}

/// The state of a pretraining run at its last evaluation (`pretrain_state.json`, naming its
/// tensors: the networks and Adam's moments, `pretrain_state_STEP.safetensors`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct PretrainState {
    config: PretrainConfig,
    step: usize,
    tensors: String,
    losses: Vec<LossRow>,
    evals: Vec<IouRow>,
    recent: Vec<f64>,
    seconds: f64,
}

const STATE_JSON: &str = "pretrain_state.json";

/// What [`pretrain_encoder`] reports as it goes.
pub enum PretrainEvent<'a> {
    /// The clouds are built: training and measured clouds, seconds.
    Data { train: usize, test: usize, seconds: f64 },
    /// A step's loss.
    Step { step: usize, bce: f64 },
    /// An evaluation.
    Eval { loss: &'a LossRow, rows: &'a [IouRow] },
}

/// Pretrains a VN encoder with an occupancy decoder on bottles, bowls and mugs, and writes it
/// into `dir` as a [`PretrainedEncoder`] (`encoder.safetensors`, then `encoder.json`). A
/// folder that holds a finished encoder of the same settings is returned as it is; one that
/// holds a killed run's state of the same settings resumes from it; another run's is an error.
pub fn pretrain_encoder(
    config: &PretrainConfig,
    dir: impl AsRef<Path>,
    on_event: &mut dyn FnMut(PretrainEvent),
) -> Result<PretrainReport> {
    config.check()?;
    let dir = dir.as_ref();
    let state = match claim(config, dir)? {
        Claim::Done(report) => return Ok(report),
        Claim::Resume(state) => Some(state),
        Claim::New => None,
    };
    crate::io::create_folder(dir)?;

    let data_start = std::time::Instant::now();
    let (train, test) = pretraining_clouds(config)?;
    let data_seconds = data_start.elapsed().as_secs_f64();
    on_event(PretrainEvent::Data { train: train.len(), test: test.len(), seconds: data_seconds });
    let pools = Pools::new(&train);
    let first: Vec<&OccCloud> = pools.all.iter().filter_map(|v| v.first().copied()).collect();
    let nets = Occupancy::new(config, &first)?;
    let mut adam =
        Adam::new(named_vars(&nets.varmap), AdamOptions { lr: config.lr, ..AdamOptions::default() })?;
    let mut state = match state {
        Some(s) => {
            restore(dir, &s, &nets, &mut adam)?;
            s
        }
        None => PretrainState {
            config: config.clone(),
            step: 0,
            tensors: String::new(),
            losses: Vec::new(),
            evals: Vec::new(),
            recent: Vec::new(),
            seconds: 0.0,
        },
    };
    let schedule = LrSchedule::Cosine { final_fraction: config.lr_final_fraction };
    let mut span = Span::default();
    let mut began = std::time::Instant::now();
    for step in state.step + 1..=config.steps {
        let ramp =
            if config.warmup_steps > 0 { (step as f64 / config.warmup_steps as f64).min(1.0) } else { 1.0 };
        let lr = ramp * schedule.rate(config.lr, step as u64, config.steps as u64);
        adam.params.lr = lr;
        let (value, sdf_l1, positives) = train_step(config, step, &pools, &nets, &mut adam)?;
        span.add(value, sdf_l1, positives);
        state.recent.push(value);
        if state.recent.len() > 20 {
            state.recent.remove(0);
        }
        on_event(PretrainEvent::Step { step, bce: value });
        if step % config.eval_every == 0 || step == config.steps {
            let row = span.row(step, lr, config.sdf_head());
            span = Span::default();
            let rows = nets.evaluate(&test, step)?;
            on_event(PretrainEvent::Eval { loss: &row, rows: &rows });
            state.losses.push(row);
            state.evals.extend(rows);
            state.step = step;
            state.seconds += began.elapsed().as_secs_f64();
            began = std::time::Instant::now();
            if step < config.steps {
                save_state(dir, &mut state, &nets, &adam)?;
            }
        }
    }
    finish(dir, state, &nets, data_seconds)
}

/// What a folder holds for a pretraining run of `config`.
enum Claim {
    /// The finished encoder of these settings.
    Done(PretrainReport),
    /// A killed run of these settings, to resume.
    Resume(PretrainState),
    /// Nothing yet.
    New,
}

/// Reads what `dir` holds; another run's encoder or state is an error.
fn claim(config: &PretrainConfig, dir: &Path) -> Result<Claim> {
    if crate::io::artifact::is_present::<PretrainReport>(dir) {
        let done: PretrainReport = crate::io::artifact::read_manifest(dir)?;
        if done.config == *config {
            return Ok(Claim::Done(done));
        }
        return Err(Error::invalid(
            format!("encoder folder {}", dir.display()),
            "holds an encoder pretrained with other settings (remove it or choose another folder)",
        ));
    }
    let state_path = dir.join(STATE_JSON);
    match crate::io::input::read_input_if_present(&state_path, crate::io::input::InputKind::Config)? {
        Some(bytes) => {
            let s: PretrainState =
                serde_json::from_slice(&bytes).map_err(Error::json(format!("{}", state_path.display())))?;
            if s.config != *config {
                return Err(Error::invalid(
                    format!("encoder folder {}", dir.display()),
                    "holds a pretraining run of other settings (remove it or choose another folder)",
                ));
            }
            Ok(Claim::Resume(s))
        }
        None => Ok(Claim::New),
    }
}

/// Sets the networks and Adam's moments to a killed run's last saved state.
fn restore(dir: &Path, state: &PretrainState, nets: &Occupancy, adam: &mut Adam) -> Result<()> {
    let path = dir.join(&state.tensors);
    let tensors = load_tensors(&path, &nets.device)?;
    for (name, var) in named_vars(&nets.varmap) {
        let value = tensors
            .get(&name)
            .ok_or_else(|| Error::invalid(format!("{}", path.display()), format!("has no {name}")))?;
        var.set(value).map_err(candle_err(&name))?;
    }
    adam.load_state(&tensors)
}

/// One step: the step's clouds and query picks (from the step's own seed), the losses, the
/// clipped Adam step. Returns the BCE, the distance head's L1 (if any) and the share of inside
/// labels.
fn train_step(
    config: &PretrainConfig,
    step: usize,
    pools: &Pools,
    nets: &Occupancy,
    adam: &mut Adam,
) -> Result<(f64, Option<f64>, f64)> {
    let mut rng = stream_rng(config.seed, Stream::PretrainStep(step as u64));
    let clouds = pools.draw(config.batch, config.family_batch, config.fused_share, &mut rng);
    let picks: Vec<Vec<usize>> = clouds
        .iter()
        .map(|c| (0..config.samples_per_step).map(|_| rng.random_range(0..c.points.len())).collect())
        .collect();
    let latent = nets.latents(&clouds)?;
    let Decoded { logits, labels: lab, sdf } = nets.decode(&latent, &clouds, &picks)?;
    let bce = bce_with_logits(&logits, &lab).map_err(candle_err("occupancy loss"))?;
    let (loss, sdf_l1) = match &sdf {
        Some((predicted, truth)) => {
            let l = l1(predicted, truth).map_err(candle_err("distance loss"))?;
            let total = (&bce + (&l * config.sdf_weight).map_err(candle_err("distance loss"))?)
                .map_err(candle_err("loss"))?;
            (total, Some(l.to_scalar::<f32>().map_err(candle_err("distance loss"))? as f64))
        }
        None => (bce.clone(), None),
    };
    let value = bce.to_scalar::<f32>().map_err(candle_err("loss"))? as f64;
    let total = loss.to_scalar::<f32>().map_err(candle_err("loss"))? as f64;
    if !(value.is_finite() && total.is_finite()) {
        return Err(Error::Diverged {
            detail: format!("encoder pretraining at step {step}: the loss is {total} (BCE {value})"),
        });
    }
    let grads = loss.backward().map_err(candle_err("backward"))?;
    adam.step_clipped(&grads, config.clip_norm)?;
    let positives = lab.mean_all().and_then(|m| m.to_scalar::<f32>()).map_err(candle_err("labels"))? as f64;
    Ok((value, sdf_l1, positives))
}

/// The sums of the steps since the last evaluation.
#[derive(Default)]
struct Span {
    loss: f64,
    sdf: f64,
    positives: f64,
    n: usize,
}

impl Span {
    fn add(&mut self, loss: f64, sdf_l1: Option<f64>, positives: f64) {
        self.loss += loss;
        self.sdf += sdf_l1.unwrap_or(0.0);
        self.positives += positives;
        self.n += 1;
    }

    /// The evaluation's loss row: the span's means.
    fn row(&self, step: usize, lr: f64, sdf_head: bool) -> LossRow {
        let n = self.n as f64;
        LossRow {
            step,
            bce: self.loss / n,
            base_rate_bce: base_rate_entropy(self.positives / n),
            lr,
            sdf_l1: sdf_head.then(|| self.sdf / n),
        }
    }
}

/// Saves the run's state: this step's tensors under their own name, then the JSON that names
/// them, then the previous step's removed, so that a kill anywhere leaves a JSON and its tensors.
fn save_state(dir: &Path, state: &mut PretrainState, nets: &Occupancy, adam: &Adam) -> Result<()> {
    let mut tensors = adam.state()?;
    for (name, var) in named_vars(&nets.varmap) {
        tensors.insert(name, var.as_tensor().clone());
    }
    let previous =
        std::mem::replace(&mut state.tensors, format!("pretrain_state_{:07}.safetensors", state.step));
    save_tensors(dir.join(&state.tensors), &tensors)?;
    let json = serde_json::to_vec_pretty(&state).map_err(Error::json("pretraining state"))?;
    crate::io::write_atomic(dir.join(STATE_JSON), &json)?;
    remove_if_present(&dir.join(previous))
}

/// The finished run: its report, the encoder saved, the run's state removed.
fn finish(dir: &Path, state: PretrainState, nets: &Occupancy, data_seconds: f64) -> Result<PretrainReport> {
    let last = state.evals.iter().map(|r| r.step).max().unwrap_or(0);
    let test_iou: Vec<(String, f64)> = state
        .evals
        .iter()
        .filter(|r| r.step == last && r.views == "four")
        .map(|r| (r.family.clone(), r.iou_050))
        .collect();
    let mean_test_iou = test_iou.iter().map(|x| x.1).sum::<f64>() / test_iou.len().max(1) as f64;
    let report = PretrainReport {
        config: state.config,
        final_loss: state.recent.iter().sum::<f64>() / state.recent.len().max(1) as f64,
        losses: state.losses,
        evals: state.evals,
        test_iou,
        mean_test_iou,
        seconds: state.seconds,
        data_seconds,
        sha256: String::new(),
        decoder_sha256: String::new(),
        init_sha256: nets.init_sha256.clone(),
    };
    let report = PretrainedEncoder::save(dir, &nets.varmap, report)?;
    remove_if_present(&dir.join(STATE_JSON))?;
    remove_if_present(&dir.join(&state.tensors))?;
    Ok(report)
}

/// Removes a file, if there is one (a folder name, as an empty `tensors`, is left alone).
fn remove_if_present(path: &Path) -> Result<()> {
    if !path.is_file() {
        return Ok(());
    }
    std::fs::remove_file(path).map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(family: usize, fused: bool) -> OccCloud {
        OccCloud { family, fused, edges: Vec::new(), points: Vec::new(), inside: Vec::new(), sdf: Vec::new() }
    }

    #[test]
    fn a_steps_clouds_take_the_families_in_turn_and_the_fused_share_asked_for() {
        // Per family four single views and one fused, as a pretraining orientation gives.
        let train: Vec<OccCloud> = (0..3).flat_map(|f| (0..5).map(move |i| cloud(f, i == 4))).collect();
        let pools = Pools::new(&train);
        let mut rng = stream_rng(3, Stream::Main);
        let share = |fused_share: Option<f64>, rng: &mut rand_chacha::ChaCha8Rng| {
            let mut fused = 0usize;
            for _ in 0..1000 {
                let drawn = pools.draw(6, None, fused_share, rng);
                assert_eq!(drawn.iter().map(|c| c.family).collect::<Vec<_>>(), [0, 1, 2, 0, 1, 2]);
                fused += drawn.iter().filter(|c| c.fused).count();
            }
            fused as f64 / 6000.0
        };
        assert_eq!(share(Some(1.0), &mut rng), 1.0);
        assert_eq!(share(Some(0.0), &mut rng), 0.0);
        let half = share(Some(0.5), &mut rng);
        assert!((0.47..0.53).contains(&half), "{half}");
        // Without a share every cloud alike: one in five fused.
        let alike = share(None, &mut rng);
        assert!((0.18..0.22).contains(&alike), "{alike}");
        // A family with one kind only (an overfit run's fused clouds) draws from what it has.
        let fused_only: Vec<OccCloud> = (0..3).map(|f| cloud(f, true)).collect();
        let pools = Pools::new(&fused_only);
        assert!(pools.draw(6, None, Some(0.0), &mut rng).iter().all(|c| c.fused));
        // Counts per family, in family order.
        let pools = Pools::new(&train);
        let drawn = pools.draw(6, Some([1, 0, 5]), Some(0.5), &mut rng);
        assert_eq!(drawn.iter().map(|c| c.family).collect::<Vec<_>>(), [0, 2, 2, 2, 2, 2]);
    }
}
