//! `ngdf eval`

use std::path::PathBuf;

use anyhow::Context;

use nalgebra::Point3;
use ngdf::dataset::{GraspSet, Search, TrainingSet};
use ngdf::eval::{LevelSetOptions, evaluate_level_set};
use ngdf::io::Artifact;
use ngdf::model::field::FieldModel;
use ngdf::objects::asset::ObjectAsset;

/// Arguments of `ngdf eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Level-set evaluation: optimise held-out queries onto the field's zero set and test them.
    Levelset {
        /// Model checkpoint folder.
        #[arg(long)]
        model: PathBuf,
        /// The training set (its held-out queries, views and positives).
        #[arg(long)]
        data: PathBuf,
        /// The object's asset folder (for the shaking trial).
        #[arg(long)]
        object: PathBuf,
        /// Queries.
        #[arg(long, default_value_t = 50)]
        queries: usize,
        /// Adam steps.
        #[arg(long, default_value_t = 3000)]
        steps: usize,
        /// Adam's learning rate.
        #[arg(long, default_value_t = 1e-3)]
        lr: f64,
        /// Output folder: report.json and queries.csv.
        #[arg(long)]
        out: PathBuf,
        /// Also write a Rerun recording of the run.
        #[arg(long)]
        rrd: Option<PathBuf>,
    },
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let Command::Levelset { model, data, object, queries, steps, lr, out, rrd } = args.command;
    let model = FieldModel::load(&model)?;
    let set = TrainingSet::load(&data)?;
    let asset = ObjectAsset::load(&object)?;
    if asset.manifest.mesh_sha256 != set.manifest.object_mesh_sha256 {
        anyhow::bail!(
            "object {} is not the one training set {} was made for",
            object.display(),
            data.display()
        );
    }
    // The output folder before the run, not after it.
    if out.exists() && !out.is_dir() {
        anyhow::bail!("--out {} is a file, not a folder", out.display());
    }
    std::fs::create_dir_all(&out).with_context(|| format!("creating the output folder {}", out.display()))?;
    let opts = LevelSetOptions { steps, lr, ..LevelSetOptions::default() };
    let (report, paths, object_pose) = evaluate_level_set(&model, &set, &asset, queries, 0, &opts)?;
    ngdf::io::write_json(out.join("report.json"), &report)?;
    let mut csv = String::from(
        "px,py,pz,qw,qx,qy,qz,predicted_distance,train_set_error,success,collides,clean_success\n",
    );
    for q in &report.queries {
        let p = q.final_pose;
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
            p[0],
            p[1],
            p[2],
            p[3],
            p[4],
            p[5],
            p[6],
            q.predicted_distance,
            q.train_set_error,
            q.success,
            q.collides,
            q.clean_success()
        ));
    }
    ngdf::io::write_atomic(out.join("queries.csv"), csv.as_bytes())?;
    print!("{}", report.markdown());
    println!(
        "optimised {} queries x {steps} steps in {:.1} s; wrote {}",
        report.success.n,
        report.optimise_s,
        out.join("report.json").display()
    );
    if let Some(path) = rrd {
        let rec = ngdf::log::Recording::create(&path, "ngdf-levelset")?;
        let s = rec.stream();
        ngdf::log::object::log_object(s, "world/object", &asset.mesh, &[])?;
        s.log("world/object", &ngdf::log::transform(&object_pose))?;
        ngdf::log::object::log_cloud(s, "world/cloud", &set.views[0].1)?;
        ngdf::log::levelset::log_paths(s, "world/levelset", &paths)?;
        let gs = GraspSet::new(&set.train_positives())?;
        let finals: Vec<_> = paths.iter().map(|p| p.end).collect();
        let closest: Vec<_> = finals
            .iter()
            .map(|f| object_pose * gs.pose(gs.nearest(&(object_pose.inverse() * f), Search::Tree).0))
            .collect();
        ngdf::log::levelset::log_finals(s, "world/levelset", &finals, &closest)?;
        // The field over the horizontal plane through the cloud's mean, at the first final
        // pose's orientation.
        let cloud = &set.views[0].1;
        let mean = cloud.iter().map(|p| p.coords).sum::<nalgebra::Vector3<f64>>() / cloud.len() as f64;
        let rot = finals.first().map(|f| f.rotation).unwrap_or_default();
        let mut pts = Vec::new();
        for i in 0..41 {
            for j in 0..41 {
                pts.push(Point3::new(mean.x - 0.2 + 0.01 * i as f64, mean.y - 0.2 + 0.01 * j as f64, mean.z));
            }
        }
        let field = model.for_cloud(cloud)?;
        let poses: Vec<_> =
            pts.iter().map(|p| ngdf::geometry::Pose::from_parts(p.coords.into(), rot)).collect();
        let d: Vec<f64> = field.distances(&poses)?.iter().map(|d| d.iter().sum::<f64>() / 5.0).collect();
        ngdf::log::levelset::log_slice(s, "world/field_slice", &pts, &d, 0.1)?;
        println!("wrote {} (open with `rerun {}`)", rec.finish()?.display(), path.display());
    }
    Ok(())
}
