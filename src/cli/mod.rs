//! Subcommands of the `ngdf` binary.

mod dataset;
mod demo;
mod eval;
mod fit;
mod grasps;
mod info;
mod jobs;
mod model;
mod object;
mod plan;
mod robot;
mod step;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Parser, Subcommand};
use serde::de::DeserializeOwned;

/// A parser for one of the library's enums by name: `names` are its values as the command line
/// writes them, each the serde name of a variant (the name its configs, tables and recordings
/// use: one spelling). The library's types carry no clap derive; the tests below check every list.
fn library_enum<T>(names: &'static [&'static str]) -> impl TypedValueParser<Value = T>
where
    T: DeserializeOwned + Clone + Send + Sync + 'static,
{
    PossibleValuesParser::new(names).map(|s| parse_library_enum(&s).expect("a listed name parses"))
}

fn parse_library_enum<T: DeserializeOwned>(name: &str) -> Result<T, serde_json::Error> {
    serde_json::from_value(serde_json::Value::String(name.to_string()))
}

/// The command line's names of each library enum.
const FAMILIES: &[&str] = &["bottle", "bowl", "mug", "flat_bottle", "cup"];
const POSITIVES: &[&str] = &["filtered", "all"];
const GRASP_FRAMES: &[&str] = &["ngdf", "acronym"];
const POSE_INPUTS: &[&str] = &["control_points", "quaternion", "latent_frame"];
const ENGINES: &[&str] = &["fused", "reference"];
const RECIPES: &[&str] = &["toolkit", "paper"];
const METHODS: &[&str] = &[
    "ngdf",
    "ngdf_no_adam",
    "ngdf_no_ik",
    "o1",
    "omg",
    "b1",
    "b2",
    "b3",
    "b4",
    "ngdf_guarded",
    "ngdf_approach",
    "ngdf_cleared",
    "ngdf_centred",
];

/// Neural Grasp Distance Fields: objects, grasp data, training, level-set evaluation, reach-and-grasp planning, and the data stages as cluster shards.
#[derive(Debug, Parser)]
#[command(name = "ngdf", version)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Training sets: labelled query poses, positives, evaluation queries and training views.
    Dataset(dataset::Args),
    /// The end-to-end demo on one procedural mug: grasps, training set, a small NGDF, the level set.
    Demo(demo::Args),
    /// Evaluation: the level-set evaluation of a trained field (a row of the paper's Table I).
    Eval(eval::Args),
    /// Your own object in one command: a mesh file to a field (the toolkit's recipe), its level
    /// set and planned grasps, each stage cached and resumed under --out.
    Fit(fit::Args),
    /// Grasp data: sample candidates and label them by shaking in MuJoCo; relabel a published set.
    Grasps(grasps::Args),
    /// Print the versions of the toolkit, MuJoCo and candle's device, and run the MuJoCo self-test.
    Info(info::Args),
    /// Past one machine: plan the data stages as shards, run them (local, Ray, Slurm), merge.
    Jobs(jobs::Args),
    /// The field: pretrain the shape encoder, train an NGDF on one or many objects.
    Model(model::Args),
    /// Objects: make a family member, import a mesh, render what the cameras see.
    Object(object::Args),
    /// Reach-and-grasp: plan with the NGDF (or a baseline), execute with the simulated arm, score.
    Plan(plan::Args),
    /// Forward kinematics of the Panda at a configuration; a Rerun recording; URDF export.
    Robot(robot::Args),
    /// Load an MJCF file and step it: a quick check that a scene loads and simulates.
    Step(step::Args),
}

/// A progress bar of `len` `unit`s with a prefix, elapsed time, ETA and a message.
pub(crate) fn progress_bar(len: u64, prefix: impl Into<String>, unit: &str) -> indicatif::ProgressBar {
    let style = indicatif::ProgressStyle::with_template(&format!(
        "{{prefix}} [{{bar:30}}] {{pos}}/{{len}} {unit}, {{elapsed}} elapsed, ETA {{eta}} {{msg}}"
    ))
    .expect("a valid template")
    .progress_chars("=> ");
    let bar = indicatif::ProgressBar::new(len).with_style(style);
    bar.set_prefix(prefix.into());
    // Off a terminal (a log file, a cluster's stderr) indicatif draws nothing: a plain line of
    // the bar's state every PLAIN_EVERY instead.
    if !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        bar.set_draw_target(indicatif::ProgressDrawTarget::term_like_with_hz(
            Box::new(PlainLines::default()),
            1,
        ));
    }
    bar
}

/// How often a progress bar off a terminal writes its line.
const PLAIN_EVERY: std::time::Duration = std::time::Duration::from_secs(10);

/// A progress bar's terminal off a terminal: its state as a plain stderr line at most every
/// [`PLAIN_EVERY`], any other line (a bar's `println`) as it comes.
#[derive(Debug, Default)]
struct PlainLines {
    last: std::sync::Mutex<Option<std::time::Instant>>,
}

impl PlainLines {
    fn line(&self, s: &str) {
        let s = s.trim_end();
        if s.is_empty() {
            return;
        }
        if s.contains(" elapsed, ETA ") {
            let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
            if last.is_some_and(|t| t.elapsed() < PLAIN_EVERY) {
                return;
            }
            *last = Some(std::time::Instant::now());
        }
        eprintln!("{s}");
    }
}

impl indicatif::TermLike for PlainLines {
    fn width(&self) -> u16 {
        120
    }
    fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn write_line(&self, s: &str) -> std::io::Result<()> {
        self.line(s);
        Ok(())
    }
    fn write_str(&self, s: &str) -> std::io::Result<()> {
        self.line(s);
        Ok(())
    }
    fn clear_line(&self) -> std::io::Result<()> {
        Ok(())
    }
    fn flush(&self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Dataset(a) => dataset::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Fit(a) => fit::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Grasps(a) => grasps::run(a),
        Command::Info(a) => info::run(a),
        Command::Jobs(a) => jobs::run(a),
        Command::Model(a) => model::run(a),
        Command::Object(a) => object::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Robot(a) => robot::run(a),
        Command::Step(a) => step::run(a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ngdf::eval::reach::Method;
    use ngdf::grasps::import::GraspFrame;
    use ngdf::grasps::table::Positives;
    use ngdf::model::net::ngdf::PoseInput;
    use ngdf::model::train::config::TrainEngine;
    use ngdf::objects::Family;
    use ngdf::pipeline::recipe::Recipe;

    /// Every variant is listed, and every listed name parses to a distinct variant.
    fn check<T: DeserializeOwned + serde::Serialize + PartialEq + std::fmt::Debug>(
        names: &[&str],
        all: &[T],
    ) {
        let parsed: Vec<T> = names.iter().map(|n| parse_library_enum(n).expect(n)).collect();
        assert_eq!(parsed.len(), all.len(), "{names:?}");
        for v in all {
            assert_eq!(parsed.iter().filter(|p| *p == v).count(), 1, "{v:?} in {names:?}");
        }
    }

    #[test]
    fn the_command_line_names_every_variant_of_the_library_enums() {
        check(FAMILIES, &Family::ALL);
        check(POSITIVES, &[Positives::Filtered, Positives::All]);
        check(GRASP_FRAMES, &[GraspFrame::Ngdf, GraspFrame::Acronym]);
        check(POSE_INPUTS, &[PoseInput::ControlPoints, PoseInput::Quaternion, PoseInput::LatentFrame]);
        check(METHODS, &Method::ALL);
        check(ENGINES, &[TrainEngine::Fused, TrainEngine::Reference]);
        check(RECIPES, &[Recipe::Toolkit, Recipe::Paper]);
    }
}
