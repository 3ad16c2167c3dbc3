//! What a pretrained encoder reconstructs: the decoded occupancy on a grid, its IoU against the
//! shape's analytic inside, and a family member reconstructed from its clouds.

use crate::geometry::Pose;
use crate::geometry::grid::Lattice;
use crate::model::candle_err;
use crate::model::net::decoder::*;
use crate::model::net::encoder::VnEncoder;
use crate::model::pretrain::artifact::PretrainedEncoder;
use crate::model::pretrain::data::*;
use crate::objects::{Family, TriMesh, make_mesh};
use crate::perception::farthest_point_sample;
use crate::{Error, Result};
use candle_core::Tensor;
use nalgebra::{Point3, Vector3};
use std::path::Path;

/// A decoded occupancy: the probability at every node of a regular grid (world frame).
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    /// Where the nodes are.
    pub lattice: Lattice,
    /// Probability of each node, in the lattice's order.
    pub p: Vec<f32>,
}

impl OccupancyGrid {
    /// The position of node `(i, j, k)`.
    pub fn node(&self, i: usize, j: usize, k: usize) -> Point3<f64> {
        self.lattice.node(i, j, k)
    }

    fn index(&self, i: usize, j: usize, k: usize) -> usize {
        self.lattice.index(i, j, k)
    }

    /// The decoded surface: every node above `threshold` with a 6-neighbour at or below it (or
    /// on the grid's edge), with its probability.
    pub fn surface(&self, threshold: f32) -> Vec<(Point3<f64>, f32)> {
        let [nx, ny, nz] = self.lattice.dims;
        let mut out = Vec::new();
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let p = self.p[self.index(i, j, k)];
                    if p <= threshold {
                        continue;
                    }
                    let edge = i == 0 || j == 0 || k == 0 || i + 1 == nx || j + 1 == ny || k + 1 == nz;
                    let outside_next = edge
                        || [
                            self.index(i - 1, j, k),
                            self.index(i + 1, j, k),
                            self.index(i, j - 1, k),
                            self.index(i, j + 1, k),
                            self.index(i, j, k - 1),
                            self.index(i, j, k + 1),
                        ]
                        .iter()
                        .any(|&n| self.p[n] <= threshold);
                    if outside_next {
                        out.push((self.node(i, j, k), p));
                    }
                }
            }
        }
        out
    }

    /// IoU of the nodes above `threshold` against `inside(node)`.
    pub fn iou(&self, threshold: f32, inside: impl Fn(&Point3<f64>) -> bool) -> f64 {
        let [nx, ny, nz] = self.lattice.dims;
        let (mut inter, mut union) = (0usize, 0usize);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let pred = self.p[self.index(i, j, k)] > threshold;
                    let truth = inside(&self.node(i, j, k));
                    inter += usize::from(pred && truth);
                    union += usize::from(pred || truth);
                }
            }
        }
        if union == 0 { 1.0 } else { inter as f64 / union as f64 }
    }
}

/// The occupancy `decoder` reads from `encoder`'s latent of `cloud` (world frame; farthest-point
/// sampled from its first point to `points` when longer, as every use of the encoder), at the
/// nodes of a `cell_m` grid over the box `lo..hi` (world frame).
pub fn decode_grid(
    encoder: &VnEncoder,
    decoder: &OccupancyDecoder,
    points: usize,
    cloud: &[Point3<f64>],
    lo: Point3<f64>,
    hi: Point3<f64>,
    cell_m: f64,
) -> Result<OccupancyGrid> {
    use crate::model::net::encoder::ShapeEncoder;
    let lattice = Lattice::covering(&lo, &hi, cell_m, 0.0, "reconstruction grid")?;
    if cloud.len() < points {
        return Err(Error::invalid(
            "point cloud",
            format!("has {} points, fewer than the {points} the encoder encodes", cloud.len()),
        ));
    }
    let sampled = farthest_point_sample(cloud, points, 0)?;
    let mean = sampled.iter().map(|p| p.coords).sum::<Vector3<f64>>() / sampled.len() as f64;
    let centred: Vec<[f32; 3]> = sampled.iter().map(|p| (p.coords - mean).map(|x| x as f32).into()).collect();
    let latent = encoder.encode(&[centred])?;
    let total = lattice.len();
    crate::io::check_memory(
        &format!("reconstruction grid of {:?} nodes", lattice.dims),
        total as f64 * 16.0,
    )?;
    let mut p = Vec::with_capacity(total);
    let nodes: Vec<[f32; 3]> =
        (0..total).map(|n| (lattice.node_at(n).coords - mean).map(|x| x as f32).into()).collect();
    let device = latent.device().clone();
    for chunk in nodes.chunks(8192) {
        let pts = Tensor::from_vec(chunk.as_flattened().to_vec(), (1, chunk.len(), 3), &device)
            .map_err(candle_err("grid points"))?;
        let logits = decoder.forward(&latent, &pts).map_err(candle_err("decoder"))?;
        let probs = candle_nn::ops::sigmoid(&logits)
            .and_then(|t| t.flatten_all())
            .and_then(|t| t.to_vec1::<f32>())
            .map_err(candle_err("occupancy"))?;
        p.extend(probs);
    }
    Ok(OccupancyGrid { lattice, p })
}

/// A family member reconstructed by a pretrained encoder and its decoder.
#[derive(Debug, Clone)]
pub struct Reconstruction {
    /// The member's mesh (object frame).
    pub mesh: TriMesh,
    /// Its pose (object frame to world).
    pub object_pose: Pose,
    /// The cloud the encoder saw (world frame).
    pub cloud: Vec<Point3<f64>>,
    /// The decoded occupancy over the object's box, padded by 15 %.
    pub grid: OccupancyGrid,
    /// IoU of the grid's nodes against the member's signed distance, at p > 0.5 and p > 0.2.
    pub iou_050: f64,
    /// At p > 0.2.
    pub iou_020: f64,
}

/// Member `shape` of `family` as the encoder in `dir` was measured on it: its first
/// pretraining orientation (the view seed of pretraining: a held-out shape gets exactly the
/// clouds its IoU was measured on), the rig's four views fused (`fused`) or camera 0's alone;
/// the occupancy decoded on a `cell_m` grid.
pub fn reconstruct_member(
    dir: &Path,
    family: Family,
    shape: u64,
    fused: bool,
    cell_m: f64,
) -> Result<Reconstruction> {
    let device = crate::model::default_device()?;
    let pretrained = PretrainedEncoder::load_on(dir, &device)?;
    let decoder = PretrainedEncoder::load_decoder(dir, &device)?;
    let config = pretrained.report.config;
    let params = family.sample(shape);
    let mesh = make_mesh(&params, config.cell_m)?;
    let seed = crate::geometry::random::pretrain_shape_seed(config.seed, shape, family as u64);
    let views = rig_views(&mesh, config.points, seed, 1, &format!("{family} {shape}"))?;
    let RigViews { object_pose, clouds } = views.into_iter().next().expect("one orientation");
    let cloud = clouds.into_iter().find(|(f, _)| *f == fused).expect("a fused and a single view").1;
    let (lo, hi) = mesh.bounds()?;
    let pad = (hi - lo) * BOX_PADDING;
    let corners: Vec<Point3<f64>> = (0..8)
        .map(|c| {
            let pick = |a: usize| if c >> a & 1 == 0 { lo[a] - pad[a] } else { hi[a] + pad[a] };
            object_pose * Point3::new(pick(0), pick(1), pick(2))
        })
        .collect();
    let wlo = corners.iter().fold(Point3::from([f64::INFINITY; 3]), |m, p| m.inf(p));
    let whi = corners.iter().fold(Point3::from([f64::NEG_INFINITY; 3]), |m, p| m.sup(p));
    let grid = decode_grid(&pretrained.encoder, &decoder, config.points, &cloud, wlo, whi, cell_m)?;
    let sdf = params.sdf();
    let to_object = object_pose.inverse();
    let inside = |p: &Point3<f64>| {
        let q = to_object * p;
        sdf.distance([q.x, q.y, q.z]) < 0.0
    };
    let (iou_050, iou_020) = (grid.iou(0.5, inside), grid.iou(0.2, inside));
    Ok(Reconstruction { mesh, object_pose, cloud, grid, iou_050, iou_020 })
}
