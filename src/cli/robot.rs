//! `ngdf robot`

use std::path::PathBuf;

use anyhow::Context;
use ngdf::geometry::pose::to_pos_quat_wxyz;
use ngdf::robot::{HOME_Q, Panda};
use ngdf::sim::urdf_export;

/// Arguments of `ngdf robot`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Arm configuration: 7 joint angles in radians, comma-separated (default: home).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    q: Option<Vec<f64>>,
    /// Opening of each finger in metres (0 closed .. 0.04 open).
    #[arg(long, default_value_t = 0.04)]
    opening: f64,
    /// Write a Rerun recording of the robot at this configuration.
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Write the URDF generated from mjcf/panda.xml to this path (the shipped one is
    /// urdf/panda.urdf) and exit.
    #[arg(long)]
    export_urdf: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(path) = args.export_urdf {
        let urdf = urdf_export::urdf_from_scene(
            &ngdf::sim::mjcf::panda_scene()?,
            "panda",
            &urdf_export::PandaLimits,
            &[("finger_joint2", "finger_joint1")],
        )?;
        let urdf_file =
            |p: &std::path::Path| ngdf::io::read_config_text(p).is_ok_and(|t| t.contains("<robot"));
        ngdf::io::check_replaceable(&path, "a URDF file", &urdf_file)?;
        ngdf::io::write_atomic(&path, urdf.as_bytes())?;
        println!("wrote {}", path.display());
        return Ok(());
    }
    let max = ngdf::robot::panda::FINGER_MAX_OPENING_M;
    if !(0.0..=max).contains(&args.opening) {
        anyhow::bail!("--opening {}: a finger opens 0..{max} m", args.opening);
    }
    let q = args.q.unwrap_or_else(|| HOME_Q.to_vec());
    let chain = Panda::chain()?;
    let frames = chain.fk(&q).context("forward kinematics")?;
    // Four decimals, with round-off printed as 0 rather than -0.0000.
    let show = |v: &[f64]| {
        let cells: Vec<String> = v.iter().map(|x| format!("{:8.4}", (x * 1e4).round() / 1e4 + 0.0)).collect();
        format!("[{}]", cells.join(","))
    };
    for (name, pose) in chain.frame_names().zip(&frames).skip(chain.n_frames() - 2) {
        let (p, quat) = to_pos_quat_wxyz(pose);
        println!("{name:>5}: position {} m, quaternion (w, x, y, z) {}", show(&p), show(&quat));
    }
    if let Some(path) = args.rrd {
        let shown: Vec<String> = q.iter().map(|v| format!("{v:.4}")).collect();
        let rec = ngdf::log::Recording::create(
            &path,
            "ngdf-robot",
            "Panda",
            &[("q", shown.join(",")), ("opening_m", args.opening.to_string()), ("command", "robot".into())],
        )?;
        let drawing = ngdf::log::robot::RobotDrawing::panda()?;
        drawing.log(rec.stream(), ngdf::log::paths::WORLD, &q, args.opening)?;
        let path = rec.finish(ngdf::log::robot::blueprint())?;
        println!("wrote {} (open it with `rerun {}`)", path.display(), path.display());
    }
    Ok(())
}
