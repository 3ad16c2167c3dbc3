//! The paper's Table I: for a bottle, a bowl and a mug, an NGDF trained on filtered and on
//! unfiltered positives, evaluated on the level set: train-set error and grasp success (with n
//! and a 95% Wilson interval), the final predicted distance and the collision rate, beside the
//! paper's numbers.
//!
//! `cargo run --release --bin table1 -- experiments/table1.toml` (every parameter and seed is in
//! the config). Artifacts are cached under the config's `cache` folder by content, so a second
//! run, or a run with one parameter changed, rebuilds only what depends on it. Results go to the
//! config's `out` folder: results.parquet, results.csv, table1.md, table1.rrd, config.toml.

ngdf::use_mimalloc!();

// Shared with table2, which also reads the grasp tables.
#[allow(dead_code)]
mod table1_setup;

use anyhow::Context;
use ngdf::eval::{LevelSetOptions, evaluate_level_set};
use ngdf::grasps::Positives;
use ngdf::model::field::FieldModel;
use ngdf::objects::Family;
use polars::prelude::{Column, DataFrame, SerWriter};
use serde::Serialize;
use table1_setup::{Artifacts, Config, artifacts};

/// The paper's Table I: (family, filtered?) -> grasp success.
fn paper(family: Family, filtered: bool) -> f64 {
    match (family, filtered) {
        (Family::Bottle, true) => 0.88,
        (Family::Bowl, true) => 0.76,
        (Family::Mug, true) => 0.86,
        (Family::Bottle, false) => 0.48,
        (Family::Bowl, false) => 0.54,
        (Family::Mug, false) => 0.68,
    }
}

#[derive(Debug, Clone, Serialize)]
struct Row {
    object: String,
    positives: String,
    n: usize,
    /// Clean success: the trial held and the open hand did not start inside the object.
    clean_success: f64,
    clean_success_lo: f64,
    clean_success_hi: f64,
    /// The trial alone, collisions at the start included.
    success: f64,
    success_lo: f64,
    success_hi: f64,
    paper_success: f64,
    train_set_error_m: f64,
    predicted_distance_m: f64,
    collision_rate: f64,
    optimise_s: f64,
}

fn main() -> anyhow::Result<()> {
    ngdf::model::flush_subnormals();
    let path = std::env::args().nth(1).context("usage: table1 CONFIG.toml")?;
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {path}"))?;
    let config: Config = toml::from_str(&text).with_context(|| format!("config {path}"))?;
    let start = std::time::Instant::now();
    let mut rows = Vec::new();
    let rec = ngdf::log::Recording::create(config.out.join("table1.rrd"), "ngdf-table1")?;
    for &family in &config.families {
        for positives in [Positives::Filtered, Positives::All] {
            let Artifacts { asset, set, model_dir, .. } = artifacts(&config, family, positives)?;
            let model = FieldModel::load(&model_dir)?;
            let opts = LevelSetOptions { steps: config.levelset_steps, ..LevelSetOptions::default() };
            let (report, paths, object_pose) =
                evaluate_level_set(&model, &set, &asset, config.eval_queries, 0, &opts)?;
            let filtered = positives == Positives::Filtered;
            let label = if filtered { "filtered" } else { "unfiltered" };
            let entity = format!("{}/{label}", asset.manifest.name);
            let scene = ngdf::log::levelset::LevelSetScene {
                mesh: &asset.mesh,
                object_pose,
                cloud: &set.views[0].1,
                paths: &paths,
                closest: None,
                slice: None,
            };
            ngdf::log::levelset::log_run(rec.stream(), &entity, &scene)?;
            println!(
                "{} {label}: clean {}, raw {}",
                asset.manifest.name, report.clean_success, report.success
            );
            rows.push(Row {
                object: asset.manifest.name.clone(),
                positives: label.into(),
                n: report.success.n,
                clean_success: report.clean_success.rate,
                clean_success_lo: report.clean_success.lo,
                clean_success_hi: report.clean_success.hi,
                success: report.success.rate,
                success_lo: report.success.lo,
                success_hi: report.success.hi,
                paper_success: paper(family, filtered),
                train_set_error_m: report.mean_train_set_error,
                predicted_distance_m: report.mean_predicted_distance,
                collision_rate: report.collision.rate,
                optimise_s: report.optimise_s,
            });
        }
    }
    rec.finish()?;
    let secs = start.elapsed().as_secs_f64();
    let mut md = String::from(
        "| object | positives | n | clean success (95% CI) | raw trial success (95% CI) | paper | train set error (m) | predicted distance (m) | collision rate |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in &rows {
        md.push_str(&format!(
            "| {} | {} | {} | {:.2} [{:.2}, {:.2}] | {:.2} [{:.2}, {:.2}] | {:.2} | {:.4} | {:.2e} | {:.2} |\n",
            r.object,
            r.positives,
            r.n,
            r.clean_success,
            r.clean_success_lo,
            r.clean_success_hi,
            r.success,
            r.success_lo,
            r.success_hi,
            r.paper_success,
            r.train_set_error_m,
            r.predicted_distance_m,
            r.collision_rate
        ));
    }
    md.push_str(&format!(
        "\nClean success counts a final pose whose open hand overlaps the object as a failure; the raw\n\
         column is the shaking trial alone. Intervals: 95% Wilson. The paper's column is its grasp success.\n\
         seed {}; {secs:.0} s wall on this machine ({})\n",
        config.seed,
        ngdf::io::cpu_model()
    ));
    ngdf::io::write_atomic(config.out.join("table1.md"), md.as_bytes())?;
    ngdf::io::write_atomic(config.out.join("config.toml"), text.as_bytes())?;
    let col_f = |name: &str, f: &dyn Fn(&Row) -> f64| {
        Column::new(name.into(), rows.iter().map(f).collect::<Vec<f64>>())
    };
    let mut df = DataFrame::new(
        rows.len(),
        vec![
            Column::new("object".into(), rows.iter().map(|r| r.object.clone()).collect::<Vec<_>>()),
            Column::new("positives".into(), rows.iter().map(|r| r.positives.clone()).collect::<Vec<_>>()),
            Column::new("n".into(), rows.iter().map(|r| r.n as u64).collect::<Vec<_>>()),
            col_f("clean_success", &|r| r.clean_success),
            col_f("clean_success_lo", &|r| r.clean_success_lo),
            col_f("clean_success_hi", &|r| r.clean_success_hi),
            col_f("success", &|r| r.success),
            col_f("success_lo", &|r| r.success_lo),
            col_f("success_hi", &|r| r.success_hi),
            col_f("paper_success", &|r| r.paper_success),
            col_f("train_set_error_m", &|r| r.train_set_error_m),
            col_f("predicted_distance_m", &|r| r.predicted_distance_m),
            col_f("collision_rate", &|r| r.collision_rate),
            col_f("optimise_s", &|r| r.optimise_s),
        ],
    )?;
    ngdf::io::write_parquet(config.out.join("results.parquet"), &mut df)?;
    let mut csv = Vec::new();
    polars::prelude::CsvWriter::new(&mut csv).finish(&mut df)?;
    ngdf::io::write_atomic(config.out.join("results.csv"), &csv)?;
    print!("\n{md}");
    println!(
        "wrote {} (and results.parquet, results.csv, table1.rrd)",
        config.out.join("table1.md").display()
    );
    Ok(())
}
