//! `ngdf step`

use std::path::PathBuf;

use ngdf::sim::Scene;

/// Arguments of `ngdf step`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The MJCF file to load.
    mjcf: PathBuf,
    /// How many timesteps to simulate.
    #[arg(long, default_value_t = 1000)]
    steps: usize,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let scene = Scene::from_file(&args.mjcf)?;
    let summary = ngdf::sim::scene::step_summary(&scene, args.steps)?;
    println!("{}: {summary}", scene.origin());
    Ok(())
}
