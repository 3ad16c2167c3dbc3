//! Does the pretrained encoder see where a mug's handle is? A field conditioned on the encoder
//! sees its object only through the latent, so if the latent does not say on which side of the
//! cup the handle lies, no field can put a grasp on the handle. The test asks the encoder's own
//! occupancy decoder: from the latent of the four fused views, its occupancy at points inside the
//! handle, at the same points turned half a turn about the cup's axis (empty space beside the
//! cup), and, for scale, at points inside the cup's wall.
//!
//! `cargo run --release --example latent_azimuth -- ENCODER ORIENTATIONS` (a pretrained encoder's
//! folder with its decoder, e.g. `experiments/results/encoder_fused`). Prints, per mug (training
//! seeds 0-2 and held-out 60-62), the mean predicted occupancy (p > 0.5 counts as inside) of each
//! point set over random orientations: a decoder that knows the handle's side answers high on the
//! handle and low opposite it; one that does not answers alike.

ngdf::use_mimalloc!();

use candle_core::Tensor;
use nalgebra::{Point3, Vector3};
use ngdf::geometry::random::{Stream, stream_rng};
use ngdf::io::Artifact;
use ngdf::model::net::encoder::ShapeEncoder;
use ngdf::model::pretrain::artifact::PretrainedEncoder;
use ngdf::model::pretrain::data::rig_views;
use ngdf::objects::{Family, ShapeParams, make_mesh};
use rand::Rng;

fn main() -> anyhow::Result<()> {
    ngdf::model::flush_subnormals();
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(args.len() == 3, "usage: latent_azimuth ENCODER ORIENTATIONS");
    let encoder = PretrainedEncoder::load(&args[1])?;
    let device = ngdf::model::default_device()?;
    let decoder = PretrainedEncoder::load_decoder(&args[1], &device)?;
    let groups: usize = args[2].parse()?;
    anyhow::ensure!((1..=100).contains(&groups), "ORIENTATIONS {groups} is not in 1..=100");
    println!(
        "mug seed: share inside (p > 0.5) of the handle's points, the same turned half a turn, the wall's"
    );
    for seed in [0u64, 1, 2, 60, 61, 62] {
        let params = Family::Mug.sample(seed);
        let ShapeParams::Mug(m) = params else { anyhow::bail!("mug {seed} is not a mug") };
        let sdf = params.sdf();
        let mesh = make_mesh(&params, 0.0015)?;
        let (lo, hi) = mesh.bounds()?;
        // Points inside the object: the handle's lie beyond the cup's outer radius, the wall's
        // within it, above the floor.
        let mut rng = stream_rng(seed, Stream::Main);
        let (mut handle, mut wall) = (Vec::new(), Vec::new());
        while handle.len() < 200 || wall.len() < 200 {
            let p = Point3::from(Vector3::from_fn(|a, _| rng.random_range(lo[a]..hi[a])));
            if sdf.distance([p.x, p.y, p.z]) >= 0.0 {
                continue;
            }
            let r = p.x.hypot(p.y);
            if r > m.radius_m + 0.001 && handle.len() < 200 {
                handle.push(p);
            } else if r < m.radius_m && p.z > lo.z + m.floor_m + 0.002 && wall.len() < 200 {
                wall.push(p);
            }
        }
        let opposite: Vec<Point3<f64>> = handle.iter().map(|p| Point3::new(-p.x, -p.y, p.z)).collect();
        let views = rig_views(&mesh, encoder.points(), 1000 + seed, groups, "mug")?;
        let mut shares = [0.0; 3];
        for v in &views {
            let (_, cloud) = v.clouds.iter().find(|(fused, _)| *fused).expect("a fused view");
            let mean = cloud.iter().map(|p| p.coords).sum::<Vector3<f64>>() / cloud.len() as f64;
            let centred = |p: &Point3<f64>| -> [f32; 3] { (p.coords - mean).map(|x| x as f32).into() };
            let latent = encoder.encoder.encode(&[cloud.iter().map(centred).collect()])?;
            for (k, set) in [&handle, &opposite, &wall].into_iter().enumerate() {
                let pts: Vec<f32> = set.iter().flat_map(|p| centred(&(v.object_pose * p))).collect();
                let pts = Tensor::from_vec(pts, (1, set.len(), 3), &device)?;
                let logits: Vec<f32> = decoder.forward(&latent, &pts)?.flatten_all()?.to_vec1()?;
                shares[k] +=
                    logits.iter().filter(|&&l| l > 0.0).count() as f64 / (logits.len() * views.len()) as f64;
            }
        }
        println!("{seed}: {:.2}, {:.2}, {:.2}", shares[0], shares[1], shares[2]);
    }
    Ok(())
}
