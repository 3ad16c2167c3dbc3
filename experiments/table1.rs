//! The paper's Table I: for bottles, bowls and mugs (several objects of each family and several
//! training seeds), an NGDF trained on filtered and on unfiltered positives (or on those the
//! config's `positives` names), evaluated on the level set: clean and raw grasp success pooled per
//! family (with n and a 95% Wilson interval), the filter's effect with its interval, train-set
//! error, the final predicted distance and the collision rate, beside the paper's numbers; then
//! every run.
//!
//! `cargo run --release --bin table1 -- experiments/configs/table1/table1.toml` (every parameter and seed is in
//! the config). Artifacts are cached under the config's `cache` folder by content, so a second
//! run, or a run with one parameter changed, rebuilds only what depends on it. Results go to the
//! config's `out` folder: results.parquet, results.csv, table1.md, table1.rrd, config.toml.

ngdf::use_mimalloc!();

mod common;

// Shared with table2, which also reads the grasp tables.
#[allow(dead_code)]
use anyhow::Context;
use ngdf::eval::{Rate, difference_interval, evaluate_level_set};
use ngdf::grasps::Positives;
use ngdf::model::infer::field::FieldModel;
use ngdf::objects::Family;
use ngdf::pipeline::table1::{Artifacts, Table1Config, artifacts};
use polars::prelude::{Column, DataFrame, SerWriter};
use serde::Serialize;

/// The paper's Table I: (family, filtered?) -> grasp success (its config's check admits only
/// the paper's families; a flat bottle would be read as the bottle category).
fn paper(family: Family, filtered: bool) -> f64 {
    match (family.category(), filtered) {
        (Family::Bottle, true) => 0.88,
        (Family::Bowl, true) => 0.76,
        (Family::Mug, true) => 0.86,
        (Family::Bottle, false) => 0.48,
        (Family::Bowl, false) => 0.54,
        (Family::Mug, false) => 0.68,
        (Family::FlatBottle | Family::Cup, _) => 0.0,
    }
}

/// One model's level-set evaluation.
#[derive(Debug, Clone, Serialize)]
struct Row {
    family: String,
    object: String,
    train_seed: u64,
    positives: String,
    /// Clean success: the trial held and the open hand did not start inside the object.
    clean: Rate,
    /// The trial alone, collisions at the start included.
    raw: Rate,
    collision: Rate,
    paper_success: f64,
    train_set_error_m: f64,
    predicted_distance_m: f64,
    optimise_s: f64,
}

/// A family's runs with one choice of positives pooled: every query of every object and
/// training seed.
struct Summary {
    family: Family,
    positives: &'static str,
    runs: usize,
    clean: Rate,
    raw: Rate,
    collision: Rate,
    /// The lowest and highest clean success of one run.
    clean_range: (f64, f64),
    train_set_error_m: f64,
    predicted_distance_m: f64,
}

fn summarise(rows: &[Row], family: Family, positives: &'static str) -> Option<Summary> {
    let of: Vec<&Row> =
        rows.iter().filter(|r| r.family == family.name() && r.positives == positives).collect();
    if of.is_empty() {
        return None;
    }
    let pool = |f: &dyn Fn(&Row) -> Rate| {
        Rate::new(of.iter().map(|r| f(r).successes).sum(), of.iter().map(|r| f(r).n).sum())
    };
    let mean = |f: &dyn Fn(&Row) -> f64| of.iter().map(|r| f(r)).sum::<f64>() / of.len() as f64;
    let clean_rates = of.iter().map(|r| r.clean.rate);
    Some(Summary {
        family,
        positives,
        runs: of.len(),
        clean: pool(&|r| r.clean),
        raw: pool(&|r| r.raw),
        collision: pool(&|r| r.collision),
        clean_range: (clean_rates.clone().fold(1.0, f64::min), clean_rates.fold(0.0, f64::max)),
        train_set_error_m: mean(&|r| r.train_set_error_m),
        predicted_distance_m: mean(&|r| r.predicted_distance_m),
    })
}

fn cell(r: &Rate) -> String {
    format!("{:.2} [{:.2}, {:.2}]", r.rate, r.lo, r.hi)
}

/// Per family the pooled rates of each positives' rows, then the filter's effect.
fn family_rows(md: &mut String, config: &Table1Config, rows: &[Row]) {
    let mut effects = String::new();
    for &family in &config.families {
        let f = summarise(rows, family, "filtered");
        let u = summarise(rows, family, "unfiltered");
        for s in [&f, &u].into_iter().flatten() {
            md.push_str(&format!(
                "| {} | {} | {} | {} | {} | {:.2}-{:.2} | {} | {:.2} | {:.4} | {:.2e} | {} |\n",
                s.family,
                s.positives,
                s.runs,
                s.clean.n,
                cell(&s.clean),
                s.clean_range.0,
                s.clean_range.1,
                cell(&s.raw),
                paper(s.family, s.positives == "filtered"),
                s.train_set_error_m,
                s.predicted_distance_m,
                cell(&s.collision)
            ));
        }
        if let (Some(f), Some(u)) = (&f, &u) {
            let (d, lo, hi) = difference_interval(&f.clean, &u.clean);
            effects.push_str(&format!(
                "| {} | {:+.2} [{:+.2}, {:+.2}] | {:+.2} |\n",
                family,
                d,
                lo,
                hi,
                paper(family, true) - paper(family, false)
            ));
        }
    }
    if !effects.is_empty() {
        md.push_str(
            "\nThe filter's effect on clean success, filtered minus unfiltered (95% CI, Newcombe's hybrid score interval):\n\n| family | filtered - unfiltered | paper |\n|---|---|---|\n",
        );
        md.push_str(&effects);
    }
}

/// The markdown: per family the pooled rates (the headline), the filter's effect, then every run.
fn markdown(config: &Table1Config, rows: &[Row], secs: f64) -> String {
    let mut md = String::from(
        "| family | positives | runs | n | clean success (95% CI) | one run's clean success, min-max | raw trial success (95% CI) | paper | train set error (m) | predicted distance (m) | collision rate (95% CI) |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    family_rows(&mut md, config, rows);
    md.push_str(
        "\nEvery run:\n\n| object | training seed | positives | n | clean success (95% CI) | raw trial success (95% CI) | train set error (m) | predicted distance (m) | collision rate |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {:.4} | {:.2e} | {:.2} |\n",
            r.object,
            r.train_seed,
            r.positives,
            r.clean.n,
            cell(&r.clean),
            cell(&r.raw),
            r.train_set_error_m,
            r.predicted_distance_m,
            r.collision.rate
        ));
    }
    md.push_str(&format!(
        "\nClean success counts a final pose whose open hand overlaps the object as a failure; the raw\n\
         column is the shaking trial alone. A family's row pools the queries of its {} object(s) and {} training\n\
         seed(s) (intervals: 95% Wilson on the pooled queries, which treats queries of one model as\n\
         independent; the min-max column shows the spread between models). The paper's column is its grasp\n\
         success. Networks of {} x {}, the pose given as {}; {} samples per model. Candidates and training\n\
         sets: seed {}; {secs:.0} s wall on this machine ({}).\n",
        config.object_seeds.len(),
        config.train_seeds().len(),
        config.layers,
        config.hidden,
        config.pose_input.describe(),
        config.epochs * config.epoch_samples,
        config.seed,
        ngdf::io::cpu_model()
    ));
    md
}

/// The runs as a table, one row per model.
fn frame(rows: &[Row]) -> anyhow::Result<DataFrame> {
    let col_f = |name: &str, f: &dyn Fn(&Row) -> f64| {
        Column::new(name.into(), rows.iter().map(f).collect::<Vec<f64>>())
    };
    let col_s = |name: &str, f: &dyn Fn(&Row) -> String| {
        Column::new(name.into(), rows.iter().map(f).collect::<Vec<String>>())
    };
    Ok(DataFrame::new(
        rows.len(),
        vec![
            col_s("family", &|r| r.family.clone()),
            col_s("object", &|r| r.object.clone()),
            Column::new("train_seed".into(), rows.iter().map(|r| r.train_seed).collect::<Vec<_>>()),
            col_s("positives", &|r| r.positives.clone()),
            Column::new("n".into(), rows.iter().map(|r| r.clean.n as u64).collect::<Vec<_>>()),
            col_f("clean_success", &|r| r.clean.rate),
            col_f("clean_success_lo", &|r| r.clean.lo),
            col_f("clean_success_hi", &|r| r.clean.hi),
            col_f("success", &|r| r.raw.rate),
            col_f("success_lo", &|r| r.raw.lo),
            col_f("success_hi", &|r| r.raw.hi),
            col_f("paper_success", &|r| r.paper_success),
            col_f("train_set_error_m", &|r| r.train_set_error_m),
            col_f("predicted_distance_m", &|r| r.predicted_distance_m),
            col_f("collision_rate", &|r| r.collision.rate),
            col_f("optimise_s", &|r| r.optimise_s),
        ],
    )?)
}

/// One model's level set: its row and its recording's root.
fn run_model(
    config: &Table1Config,
    rec: &ngdf::log::Recording,
    family: Family,
    object_seed: u64,
    train_seed: u64,
    positives: Positives,
) -> anyhow::Result<(Row, String)> {
    let began = std::time::Instant::now();
    let Artifacts { asset, set, model_dir, .. } =
        artifacts(config, family, object_seed, train_seed, positives)?;
    let model = FieldModel::load(&model_dir)?;
    let opts = config.levelset_options();
    let (report, paths, object_pose) =
        evaluate_level_set(&model, &set, &asset, config.eval_queries, 0, &opts)?;
    let filtered = positives == Positives::Filtered;
    let label = if filtered { "filtered" } else { "unfiltered" };
    let entity = format!("{}/{}/seed_{train_seed}/{label}", ngdf::log::paths::WORLD, asset.manifest.name);
    let scene = ngdf::log::levelset::LevelSetScene {
        results: Some(&report.queries),
        summary: Some(report.markdown()),
        ..ngdf::log::levelset::LevelSetScene::new(&asset.mesh, object_pose, &set.views[0].1, &paths)
    };
    ngdf::log::levelset::log_run(rec.stream(), &entity, &scene)?;
    println!(
        "{} seed {train_seed} {label}: clean {}, raw {} ({:.0} s)",
        asset.manifest.name,
        report.clean_success,
        report.success,
        began.elapsed().as_secs_f64()
    );
    let row = Row {
        family: family.name().into(),
        object: asset.manifest.name.clone(),
        train_seed,
        positives: label.into(),
        clean: report.clean_success,
        raw: report.success,
        collision: report.collision,
        paper_success: paper(family, filtered),
        train_set_error_m: report.mean_train_set_error,
        predicted_distance_m: report.mean_predicted_distance,
        optimise_s: report.optimise_s,
    };
    Ok((row, entity))
}

fn main() -> anyhow::Result<()> {
    common::start();
    let Some(path) = common::config_path(
        "table1",
        "The paper's Table I: level-set evaluation of single-object fields.",
        None,
    )?
    else {
        return Ok(());
    };
    let text = ngdf::io::read_toml_text(&path).with_context(|| format!("reading {path}"))?;
    let config = Table1Config::from_toml(&text, &path)?;
    let start = std::time::Instant::now();
    let mut rows = Vec::new();
    let rec = ngdf::log::Recording::create(
        config.out.join("table1.rrd"),
        "ngdf-table1",
        "Table I: level-set evaluation",
        &[("config", path.clone()), ("command", "table1".into())],
    )?;
    let mut roots = Vec::new();
    for &family in &config.families {
        for &object_seed in &config.object_seeds {
            for train_seed in config.train_seeds() {
                for &positives in &config.positives {
                    let (row, entity) = run_model(&config, &rec, family, object_seed, train_seed, positives)?;
                    rows.push(row);
                    roots.push(entity);
                }
            }
        }
    }
    rec.finish(ngdf::log::levelset::blueprint(&roots))?;
    let secs = start.elapsed().as_secs_f64();
    let mut md = markdown(&config, &rows, secs);
    md.push_str(&format!(
        "\n{}\n",
        ngdf::io::made_by(&format!("cargo run --release --bin table1 -- {path}"), secs)
    ));
    ngdf::io::write_atomic(config.out.join("table1.md"), md.as_bytes())?;
    ngdf::io::write_atomic(config.out.join("config.toml"), text.as_bytes())?;
    let mut df = frame(&rows)?;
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
