//! Shape-encoder pretraining as docs/encoder.md lays it out: gate 0 first (fit three clouds, one per
//! family, for 1500 steps; a recipe that cannot overfit them has a bug, and the full run is not
//! started), then the full run of the config, with the held-out IoU per family for single views
//! and fused views at every evaluation, next to the entropy of the base rate. Writes
//! experiments/results/encoder.md and copies the encoder (encoder.safetensors, its occupancy
//! decoder decoder.safetensors, encoder.json)
//! to experiments/results/encoder/, where the tests and the shape-conditioned fields read it.
//!
//! `cargo run --release --bin encoder -- experiments/configs/encoder/encoder.toml` (runs in runs/encoder_gate0
//! and runs/encoder; a killed run resumes from its last evaluation). Another config writes under
//! its own name: `experiments/configs/encoder/encoder_sdf.toml` to runs/encoder_sdf, experiments/results/encoder_sdf.md
//! and experiments/results/encoder_sdf/.

ngdf::use_mimalloc!();

mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use ngdf::model::pretrain::artifact::{PretrainConfig, PretrainReport};
use ngdf::model::pretrain::run::{PretrainEvent, pretrain_encoder};

/// Gate 0 passes when every family's training clouds reach this IoU (p > 0.5).
const GATE0_IOU: f64 = 0.7;

fn run(config: &PretrainConfig, dir: &Path, what: &str) -> anyhow::Result<PretrainReport> {
    let began = std::time::Instant::now();
    let report = pretrain_encoder(config, dir, &mut |event| match event {
        PretrainEvent::Data { train, test, seconds } => {
            eprintln!("{what}: {train} training clouds, {test} measured clouds, built in {seconds:.0} s")
        }
        PretrainEvent::Step { step, bce } => {
            if step % 100 == 0 {
                eprintln!("{what}: step {step}, BCE {bce:.4} ({:.0} s)", began.elapsed().as_secs_f64());
            }
        }
        PretrainEvent::Eval { loss, rows } => {
            eprintln!(
                "{what}: step {}: training BCE {:.4} (base rate {:.4})",
                loss.step, loss.bce, loss.base_rate_bce
            );
            for r in rows {
                eprintln!(
                    "  {} {}: IoU {:.3} / {:.3} (p > 0.5 / 0.2), BCE {:.4} (base {:.4}), spread {:.3}",
                    r.family, r.views, r.iou_050, r.iou_020, r.bce, r.base_rate_bce, r.latent_spread
                );
            }
        }
    })
    .with_context(|| format!("{what} in {}", dir.display()))?;
    Ok(report)
}

/// The markdown of a run's evaluations.
fn table(report: &PretrainReport) -> String {
    let mut s = String::new();
    let sdf = report.config.sdf_head();
    let _ = writeln!(
        s,
        "| step | training BCE | its base rate |{} family | views | clouds | IoU p>0.5 | IoU p>0.2 | BCE | base rate | latent spread |",
        if sdf { " training distance L1 |" } else { "" }
    );
    let _ = writeln!(s, "|---|---|---|{}---|---|---|---|---|---|---|---|", if sdf { "---|" } else { "" });
    for r in &report.evals {
        let l = report.losses.iter().find(|l| l.step == r.step);
        let _ = writeln!(
            s,
            "| {} | {} | {} |{} {} | {} | {} | {:.3} | {:.3} | {:.4} | {:.4} | {:.3} |",
            r.step,
            l.map_or("".into(), |l| format!("{:.4}", l.bce)),
            l.map_or("".into(), |l| format!("{:.4}", l.base_rate_bce)),
            match (sdf, l.and_then(|l| l.sdf_l1)) {
                (false, _) => String::new(),
                (true, Some(v)) => format!(" {v:.4} |"),
                (true, None) => " |".into(),
            },
            r.family,
            r.views,
            r.clouds,
            r.iou_050,
            r.iou_020,
            r.bce,
            r.base_rate_bce,
            r.latent_spread
        );
    }
    s
}

/// The results' title and how they were measured.
fn header(path: &Path, threads: usize) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Shape-encoder pretraining\n");
    let _ = writeln!(
        md,
        "`cargo run --release --bin encoder -- {}` at commit {} on {} ({threads} threads). IoU: mean over clouds of the \
         IoU of predicted and true occupancy on points uniform in the shape's bounding box padded by 15 %, at \
         p > 0.5 and p > 0.2; BCE beside the entropy of always answering the points' base rate (a decoder \
         that ignores the shape reaches it); latent spread: how much the clouds' invariant Gram matrices \
         Z Z^T differ (0: one latent for every shape).\n",
        path.display(),
        ngdf::io::git_commit(),
        ngdf::io::cpu_model()
    );
    md
}

/// Gate 0 (three clouds overfitted): its section of the results, or the error after writing
/// the results with the failure, the full run not started.
fn gate0(
    config: &PretrainConfig,
    path: &Path,
    name: &str,
    results: &Path,
    threads: usize,
) -> anyhow::Result<String> {
    let gate = PretrainConfig { overfit: true, steps: 1500, eval_every: 500, batch: 3, ..config.clone() };
    let g = run(&gate, &Path::new("runs").join(format!("{name}_gate0")), "gate 0")?;
    let last = g.evals.iter().map(|r| r.step).max().unwrap_or(0);
    let failed: Vec<String> = g
        .evals
        .iter()
        .filter(|r| r.step == last && r.iou_050 < GATE0_IOU)
        .map(|r| format!("{} {:.3}", r.family, r.iou_050))
        .collect();
    let mut md = header(path, threads);
    let _ = writeln!(
        md,
        "## Gate 0: three clouds overfitted\n\nShape 0 of each family, its four views fused, {} steps \
         ({:.0} s, {:.2} s a step); measured on the same clouds. Pass: IoU p>0.5 >= {GATE0_IOU} for every family.\n",
        gate.steps,
        g.seconds,
        g.seconds / gate.steps as f64
    );
    md.push_str(&table(&g));
    if !failed.is_empty() {
        md.push_str(&format!("\n**Gate 0 failed** ({}): the full run was not started.\n", failed.join(", ")));
        std::fs::write(results.join(format!("{name}.md")), &md)?;
        anyhow::bail!("gate 0 failed: {}", failed.join(", "));
    }
    Ok(md)
}

/// The full run's section of the results: its data, budget and held-out IoU.
fn full_run_section(md: &mut String, config: &PretrainConfig, full: &PretrainReport) {
    let _ = writeln!(
        md,
        "\n## The full run\n\n{} training shapes and {} held-out shapes per family, {} orientations each \
         ({} views fused and single), {} points a cloud; {} steps of {} clouds x {} queries in {:.0} s \
         ({:.2} s a step), the clouds built in {:.0} s.{} Held-out shapes, their first orientation.\n",
        config.train_shapes,
        config.test_shapes,
        config.view_groups,
        4,
        config.points,
        config.steps,
        config.batch,
        config.samples_per_step,
        full.seconds,
        full.seconds / config.steps as f64,
        full.data_seconds,
        if let Some(share) = config.fused_share {
            format!(" A step's cloud is a fused one with probability {share} (else a single view).")
        } else {
            String::new()
        } + &if let Some(counts) = config.family_batch {
            format!(
                " A step's clouds: {} bottles, {} bowls and {} mugs (not the families in turn).",
                counts[0], counts[1], counts[2]
            )
        } else {
            String::new()
        } + &if let Some(init) = &config.init {
            format!(
                " Started from the encoder and decoder of `{init}` (encoder SHA-256 {}), Adam afresh.",
                &full.init_sha256[..12.min(full.init_sha256.len())]
            )
        } else {
            String::new()
        } + &if config.sdf_head() {
            format!(
                " The decoder has a second head, regressing the signed distance clamped to +-{:.0} mm \
                 over {:.0} mm, its L1 loss weighted {} beside the BCE.",
                ngdf::model::pretrain::data::SDF_CLAMP_M * 1e3,
                ngdf::model::pretrain::data::SDF_CLAMP_M * 1e3,
                config.sdf_weight
            )
        } else {
            String::new()
        }
    );
    md.push_str(&table(full));
    let _ = writeln!(
        md,
        "\nFinal held-out IoU (p > 0.5, four views): {} (mean {:.3}). Goal (issue 17): >= 0.80 for bottles, \
         >= 0.65 for bowls and mugs.",
        full.test_iou.iter().map(|(f, v)| format!("{f} {v:.3}")).collect::<Vec<_>>().join(", "),
        full.mean_test_iou
    );
}

fn main() -> anyhow::Result<()> {
    // The log only: the committed encoders were pretrained without flushing subnormals.
    ngdf::init_logging();
    let Some(path) = common::config_path(
        "encoder",
        "Shape-encoder pretraining on occupancy: gate 0 (three clouds overfitted), then the full run.",
        Some("experiments/configs/encoder/encoder.toml"),
    )?
    else {
        return Ok(());
    };
    let path = PathBuf::from(path);
    let config: PretrainConfig = ngdf::io::read_toml(&path)?;
    config.check().with_context(|| format!("checking {}", path.display()))?;
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .with_context(|| format!("config {} has no file name", path.display()))?;
    let results = Path::new("experiments/results");
    let threads = rayon::current_num_threads();

    // A warm start begins from an encoder that passed its own gate 0 with this recipe; fitting
    // three clouds from trained weights would test nothing.
    let mut md = match &config.init {
        None => gate0(&config, &path, name, results, threads)?,
        Some(init) => {
            header(&path, threads)
                + &format!(
                    "## Warm start\n\nThe run starts from the encoder and decoder of `{init}` (which passed \
                     gate 0), so gate 0 is not rerun.\n"
                )
        }
    };
    let run_dir = Path::new("runs").join(name);
    let full = run(&config, &run_dir, "pretraining")?;
    full_run_section(&mut md, &config, &full);
    let out = results.join(name);
    std::fs::create_dir_all(&out)?;
    for f in ["encoder.safetensors", "decoder.safetensors", "encoder.json"] {
        std::fs::copy(run_dir.join(f), out.join(f)).with_context(|| format!("copying {f}"))?;
    }
    std::fs::write(results.join(format!("{name}.md")), &md)?;
    println!("{md}");
    Ok(())
}
