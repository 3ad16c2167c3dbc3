//! `ngdf info`

use anyhow::Context;
use ngdf::sim::{runtime, selftest};

/// Arguments of `ngdf info`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Steps of the falling-box self-test (0.002 s each).
    #[arg(long, default_value_t = 1500)]
    steps: usize,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    println!("ngdf {}", ngdf::VERSION);
    runtime::ensure()?;
    println!(
        "MuJoCo {} (bindings built for {}; library from {})",
        runtime::linked_version(),
        runtime::expected_version(),
        runtime::LIB_DIR
    );
    let device = ngdf::model::default_device()?;
    println!("candle device: {}", ngdf::model::describe_device(&device));

    let scene = selftest::falling_box_scene()?;
    let out = selftest::run_falling_box(&scene, args.steps)?;
    println!(
        "self-test: box of half-edge {:.3} m dropped from 0.3 m, {} steps ({:.2} s simulated, {:.0} steps/s): \
         rests at z = {:.4} m, speed {:.1e} m/s, tilt {:.2} deg",
        selftest::BOX_HALF_EDGE_M,
        out.steps,
        out.sim_time_s,
        out.steps_per_s,
        out.final_height_m,
        out.final_speed_m_s,
        out.tilt_rad.to_degrees()
    );
    out.check().context("MuJoCo self-test failed")?;
    println!("self-test: ok");
    Ok(())
}
