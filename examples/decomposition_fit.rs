//! How far an object's convex parts (what MuJoCo collides, and what a trial's "open hand inside"
//! is scored against) stand outside its mesh (what the cameras see): points drawn on the surface
//! of the parts' union, each one's distance outside the mesh.
//!
//! `cargo run --release --example decomposition_fit -- OBJECT...`: asset folders (e.g.
//! `runs/cache/realworld/objects/024_bowl_*`: their parts as saved) or `FAMILY:SEED` (e.g.
//! `bowl:100`: the default decomposition before any refit, as `decompose_fitted` first makes
//! it). Prints, per object, the parts, their summed volume over the mesh's, and the share of the
//! union's surface more than 1, 2 and 4 mm outside the mesh with the 99th percentile and the
//! largest distance. docs/realworld.md ("Convex parts") quotes its output.

ngdf::use_mimalloc!();

use ngdf::io::Artifact;
use ngdf::objects::asset::ObjectAsset;
use ngdf::objects::decompose::{DecomposeOptions, FIT_SAMPLES, decompose_retrying, fit_report};
use ngdf::objects::{DEFAULT_CELL_M, Family, TriMesh, make_mesh};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(!args.is_empty(), "usage: decomposition_fit OBJECT...");
    println!("| object | parts | volume ratio | > 1 mm | > 2 mm | > 4 mm | p99 (mm) | max (mm) |");
    println!("|---|---|---|---|---|---|---|---|");
    for arg in &args {
        let (name, mesh, parts): (String, TriMesh, Vec<TriMesh>) = match arg.split_once(':') {
            Some((family, seed)) => {
                let family = *Family::ALL
                    .iter()
                    .find(|f| f.name() == family)
                    .ok_or_else(|| anyhow::anyhow!("{arg}: no family {family}"))?;
                let seed: u64 = seed.parse().map_err(|e| anyhow::anyhow!("{arg}: seed: {e}"))?;
                let mesh = make_mesh(&family.sample(seed), DEFAULT_CELL_M)?;
                let (parts, _, _) = decompose_retrying(&mesh, &DecomposeOptions::default())?;
                (format!("{family}_{seed}"), mesh, parts)
            }
            None => {
                let asset = ObjectAsset::load(arg)?;
                (asset.manifest.name, asset.mesh, asset.parts)
            }
        };
        let fit = fit_report(&mesh, &parts, FIT_SAMPLES, 0)?;
        let volume: f64 = parts.iter().map(TriMesh::signed_volume).sum();
        println!(
            "| {name} | {} | {:.2} | {:.3} | {:.3} | {:.3} | {:.1} | {:.1} |",
            parts.len(),
            volume / mesh.signed_volume(),
            fit.share_outside(0.001),
            fit.share_outside(0.002),
            fit.share_outside(0.004),
            1e3 * fit.quantile(0.99),
            1e3 * fit.quantile(1.0),
        );
    }
    Ok(())
}
