//! Subcommands of the `ngdf` binary.

mod dataset;
mod demo;
mod eval;
mod grasps;
mod info;
mod model;
mod object;
mod plan;
mod robot;
mod step;

use clap::{Parser, Subcommand};

/// Neural Grasp Distance Fields: objects, grasp data, training, level-set evaluation and reach-and-grasp planning.
#[derive(Debug, Parser)]
#[command(name = "ngdf", version, about)]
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
    /// Grasp data: sample candidates and label them by shaking in MuJoCo; relabel a published set.
    Grasps(grasps::Args),
    /// Print the versions of the toolkit, MuJoCo and candle's device, and run the MuJoCo self-test.
    Info(info::Args),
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
    bar
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Dataset(a) => dataset::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Grasps(a) => grasps::run(a),
        Command::Info(a) => info::run(a),
        Command::Model(a) => model::run(a),
        Command::Object(a) => object::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Robot(a) => robot::run(a),
        Command::Step(a) => step::run(a),
    }
}
