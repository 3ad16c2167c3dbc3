//! `ngdf object`

use std::path::PathBuf;

use anyhow::Context;
use ngdf::geometry::Pose;
use ngdf::io::Artifact;
use ngdf::objects::asset::ObjectAsset;
use ngdf::objects::import::ImportOptions;
use ngdf::objects::mjcf::ObjectPhysics;
use ngdf::objects::{DEFAULT_CELL_M, Family};
use ngdf::perception::{default_rig, farthest_point_sample, fuse, render_rig};

/// Arguments of `ngdf object`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Make a member of a shape family and write its asset folder.
    Make {
        /// bottle, bowl or mug.
        #[arg(long, value_parser = super::library_enum::<Family>(super::FAMILIES))]
        family: Family,
        /// Seed of the member's parameters.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Asset folder to write (default: runs/objects/FAMILY_SEED).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also write a Rerun recording of the mesh and its convex parts.
        #[arg(long)]
        rrd: Option<PathBuf>,
        /// Replace another object in the output folder.
        #[arg(long)]
        replace: bool,
    },
    /// Import an OBJ or STL file and write its asset folder.
    Import {
        /// The mesh file.
        file: PathBuf,
        /// Multiply coordinates by this (0.001 for millimetres).
        #[arg(long, default_value_t = 1.0)]
        scale: f64,
        /// Asset folder to write.
        #[arg(long)]
        out: PathBuf,
        /// The object's mass (kg) in simulation (default: the protocol's 0.5 kg).
        #[arg(long, conflicts_with = "density")]
        mass_kg: Option<f64>,
        /// The object's density (kg/m^3): its mass is this times the mesh's volume.
        #[arg(long)]
        density: Option<f64>,
        /// Also write a Rerun recording.
        #[arg(long)]
        rrd: Option<PathBuf>,
        /// Replace another object in the output folder.
        #[arg(long)]
        replace: bool,
    },
    /// Render an asset with the four-camera rig into a fused, farthest-point-sampled cloud.
    Render {
        /// Asset folder.
        asset: PathBuf,
        /// Points to keep.
        #[arg(long, default_value_t = 1500)]
        points: usize,
        /// Depth noise, standard deviation (m).
        #[arg(long, default_value_t = 0.001)]
        noise: f64,
        /// Seed of the noise.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Write a Rerun recording of the object, the cameras and the cloud.
        #[arg(long)]
        rrd: Option<PathBuf>,
    },
}

pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Command::Make { family, seed, out, rrd, replace } => {
            let name = format!("{family}_{seed}");
            let out = out.unwrap_or_else(|| PathBuf::from("runs/objects").join(&name));
            let asset = ObjectAsset::from_family(&name, family.sample(seed), seed, DEFAULT_CELL_M)?;
            finish(&asset, &out, rrd, replace)
        }
        Command::Import { file, scale, out, mass_kg, density, rrd, replace } => {
            import(file, scale, out, mass_kg, density, rrd, replace)
        }
        Command::Render { asset, points, noise, seed, rrd } => render(asset, points, noise, seed, rrd),
    }
}

/// The physics of `--mass-kg M` (the rest the protocol's), checked and named by the flag.
pub(super) fn mass_physics(mass_kg: f64) -> anyhow::Result<ObjectPhysics> {
    let physics = ObjectPhysics { mass_kg, ..ObjectPhysics::default() };
    physics.check().with_context(|| format!("--mass-kg {mass_kg:?}"))?;
    Ok(physics)
}

/// `ngdf object import`: the mesh repaired, its physics from the flags, the asset written.
fn import(
    file: PathBuf,
    scale: f64,
    out: PathBuf,
    mass_kg: Option<f64>,
    density: Option<f64>,
    rrd: Option<PathBuf>,
    replace: bool,
) -> anyhow::Result<()> {
    let name = ngdf::objects::import::asset_name(&file).unwrap_or_else(|| "object".into());
    let options = ImportOptions { scale, ..ImportOptions::default() };
    let physics = match (mass_kg, density) {
        (Some(m), _) => mass_physics(m)?,
        (None, Some(d)) => {
            // The volume is the repaired mesh's: read it once more (cheap beside the
            // decomposition) rather than guess it.
            let (mesh, _) = ngdf::objects::import::import_mesh(&file, &options)?;
            ObjectPhysics::from_density(d, mesh.signed_volume())?
        }
        (None, None) => ObjectPhysics::default(),
    };
    let asset = ObjectAsset::from_file(&name, &file, options, physics)?;
    if let ngdf::objects::asset::ObjectSource::File { report, .. } = &asset.manifest.source {
        println!("import: {}", serde_json::to_string(report)?);
    }
    finish(&asset, &out, rrd, replace)
}

/// `ngdf object render`: the rig's fused cloud of an asset, farthest-point sampled, recorded.
fn render(asset: PathBuf, points: usize, noise: f64, seed: u64, rrd: Option<PathBuf>) -> anyhow::Result<()> {
    if points == 0 {
        anyhow::bail!("--points 0: a cloud needs at least one point");
    }
    let a = ObjectAsset::load(&asset)?;
    let parry = a.mesh.to_parry()?;
    let centre = a.mesh.volume_centroid().context("object without volume")?;
    let rig = default_rig(&centre)?;
    let mut rng = ngdf::geometry::random::stream_rng(seed, ngdf::geometry::random::Stream::Main);
    let images = render_rig(&rig, &parry, &Pose::identity(), 3.0, Some((noise, &mut rng)))?;
    let cloud = fuse(&rig, &images)?;
    let n = points.min(cloud.len());
    let sampled = farthest_point_sample(&cloud, n, 0)?;
    println!(
        "{}: {} points seen by {} cameras, {} kept by farthest-point sampling (seed {seed})",
        asset.display(),
        cloud.len(),
        rig.len(),
        sampled.len()
    );
    if let Some(path) = rrd {
        let rec = ngdf::log::Recording::create(
            &path,
            "ngdf-object",
            &format!("render {}", a.manifest.name),
            &[
                ("object", a.manifest.name.clone()),
                ("seed", seed.to_string()),
                ("command", "object render".into()),
            ],
        )?;
        let world = ngdf::log::paths::WORLD;
        ngdf::log::object::log_object(rec.stream(), world, &Pose::identity(), &a.mesh, &a.parts)?;
        ngdf::log::object::log_cameras(rec.stream(), world, &rig, Some(&images))?;
        ngdf::log::object::log_cloud(rec.stream(), world, &sampled)?;
        println!("wrote {}", rec.finish(ngdf::log::object::blueprint(rig.len()))?.display());
    }
    Ok(())
}

fn finish(asset: &ObjectAsset, out: &PathBuf, rrd: Option<PathBuf>, replace: bool) -> anyhow::Result<()> {
    let manifest = asset.save_with(out, replace)?;
    let m = &asset.manifest;
    println!(
        "{}: {} triangles, volume {:.1} cm^3, {} convex parts covering {:.3}x its volume; wrote {}",
        m.name,
        asset.mesh.triangles.len(),
        m.volume_m3 * 1e6,
        m.decomposition.1.parts,
        m.decomposition.1.volume_ratio,
        manifest.display()
    );
    if let Some(path) = rrd {
        let rec = ngdf::log::Recording::create(
            &path,
            "ngdf-object",
            &m.name,
            &[("object", m.name.clone()), ("command", "object make/import".into())],
        )?;
        let world = ngdf::log::paths::WORLD;
        ngdf::log::object::log_object(rec.stream(), world, &Pose::identity(), &asset.mesh, &asset.parts)?;
        println!("wrote {}", rec.finish(ngdf::log::object::blueprint(0))?.display());
    }
    Ok(())
}
