//! What encoder pretraining learns from: the shapes of the three families seen by the rig (each
//! camera's cloud and the four fused, farthest-point sampled), their occupancy and signed
//! distance queries, the pools a step draws from, and the losses.

use crate::geometry::Pose;
use crate::geometry::random::{Stream, stream_rng, uniform_rotation};
use crate::model::net::encoder::POINT_SCALE;
use crate::model::net::vn::edge_features;
use crate::model::pretrain::artifact::PretrainConfig;
use crate::objects::mesh::SurfaceSampler;
use crate::objects::{Family, ShapeParams, TriMesh, make_mesh};
use crate::perception::camera::{back_project, default_rig, fuse, render_rig};
use crate::perception::farthest_point_sample;
use crate::{Error, Result};
use candle_core::Tensor;
use nalgebra::{Point3, Translation3, Vector3};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

/// The signed distance the decoder's second head regresses is clamped to +-this (m) and
/// divided by it, so its targets lie in [-1, 1] (docs/encoder.md: 10 mm).
pub const SDF_CLAMP_M: f64 = 0.01;

/// Mean absolute difference of two tensors of one shape.
pub(crate) fn l1(a: &Tensor, b: &Tensor) -> candle_core::Result<Tensor> {
    (a - b)?.abs()?.mean_all()
}

/// Mean binary cross-entropy of logits against 0/1 targets, stable for large |logits|.
pub fn bce_with_logits(logits: &Tensor, target: &Tensor) -> candle_core::Result<Tensor> {
    // max(x, 0) - x y + ln(1 + e^-|x|)
    let loss = ((logits.relu()? - (logits * target)?)? + (logits.abs()?.neg()?.exp()? + 1.0)?.log()?)?;
    loss.mean_all()
}

/// The entropy (nats) of a coin with heads probability `p`: the BCE of always answering `p`.
pub fn base_rate_entropy(p: f64) -> f64 {
    if p <= 0.0 || p >= 1.0 { 0.0 } else { -(p * p.ln() + (1.0 - p) * (1.0 - p).ln()) }
}

/// One cloud of a shape with its occupancy queries, both in the cloud's mean frame.
#[derive(Debug, Clone)]
pub(crate) struct OccCloud {
    /// Index of the family in [`FAMILIES`].
    pub(crate) family: usize,
    /// The four views fused (else one camera's).
    pub(crate) fused: bool,
    /// Edge features `(3, 3, points * k)` of the cloud scaled by [`POINT_SCALE`].
    pub(crate) edges: Vec<f32>,
    /// Query points (m).
    pub(crate) points: Vec<[f32; 3]>,
    /// 1 inside, 0 outside.
    pub(crate) inside: Vec<f32>,
    /// The signed distance of each query clamped to +-[`SDF_CLAMP_M`] over it (inside negative).
    pub(crate) sdf: Vec<f32>,
}

/// The families, in the order of [`OccCloud::family`].
pub(crate) const FAMILIES: [Family; 3] = [Family::Bottle, Family::Bowl, Family::Mug];

/// Which queries a shape's clouds carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Queries {
    /// Training: a third uniform in the padded box, a third within N(0, 3 mm) of the surface,
    /// a third within N(0, 12 mm).
    Training,
    /// Evaluation: all uniform in the padded box.
    BoxUniform,
}

/// The box padding of the queries: 15 % of each side.
pub(crate) const BOX_PADDING: f64 = 0.15;

/// Depth noise of the pretraining views (m), as the training sets' views have.
pub(crate) const DEPTH_NOISE_M: f64 = 0.001;

/// A shape seen as pretraining sees it: the object's pose (object frame to world, its centroid
/// at the rig's centre) and the clouds of that orientation (world frame, farthest-point sampled):
/// each rig camera's in turn, then the four fused.
#[derive(Debug, Clone, PartialEq)]
pub struct RigViews {
    /// The object's pose.
    pub object_pose: Pose,
    /// `(fused, cloud)`: the four single views (cameras 0-3), then their fusion.
    pub clouds: Vec<(bool, Vec<Point3<f64>>)>,
}

/// `groups` orientations of `mesh` (each uniform on SO(3), drawn from `seed`), each seen by the
/// four cameras of the default rig with 1 mm depth noise, every cloud farthest-point sampled
/// (from a random start) to `points`: the clouds encoder pretraining learns from, and those a
/// reconstruction shows. An error naming the shape when a view has fewer than `points` points.
pub fn rig_views(
    mesh: &TriMesh,
    points: usize,
    seed: u64,
    groups: usize,
    what: &str,
) -> Result<Vec<RigViews>> {
    let centroid = mesh.volume_centroid().ok_or_else(|| Error::invalid(what, "has no volume"))?;
    let parry = mesh.to_parry()?;
    let rig = default_rig(&Point3::origin())?;
    let mut rng = stream_rng(seed, Stream::Main);
    let mut seen = Vec::with_capacity(groups);
    for _ in 0..groups {
        let rot = uniform_rotation(&mut rng);
        let object_pose = Pose::from_parts(Translation3::from(-(rot * centroid.coords)), rot);
        let images = render_rig(&rig, &parry, &object_pose, 3.0, Some((DEPTH_NOISE_M, &mut rng)))?;
        let mut clouds: Vec<(bool, Vec<Point3<f64>>)> =
            rig.iter().zip(&images).map(|(c, im)| (false, back_project(c, im))).collect();
        clouds.push((true, fuse(&rig, &images)?));
        for (fused, cloud) in &mut clouds {
            if cloud.len() < points {
                return Err(Error::invalid(
                    what,
                    format!(
                        "a {} cloud has {} points, fewer than the {points} to sample",
                        if *fused { "fused" } else { "single-view" },
                        cloud.len(),
                    ),
                ));
            }
            let start = rng.random_range(0..cloud.len());
            *cloud = farthest_point_sample(cloud, points, start)?;
        }
        seen.push(RigViews { object_pose, clouds });
    }
    Ok(seen)
}

/// The clouds of one shape: per orientation (`groups` of them, [`rig_views`]), the four rig
/// cameras' views and their fusion, with `queries` occupancy queries of the orientation
/// (`kind`), labelled by the signed distance. The clouds are drawn before the queries, so both
/// kinds give the same clouds for a seed.
pub(crate) fn shape_clouds(
    params: &ShapeParams,
    config: &PretrainConfig,
    seed: u64,
    groups: usize,
    queries: usize,
    kind: Queries,
) -> Result<Vec<OccCloud>> {
    let family = FAMILIES.iter().position(|f| *f == params.family()).expect("a known family");
    let what = format!("pretraining shape {} (view seed {seed})", params.family());
    let mesh = make_mesh(params, config.cell_m)?;
    let sdf = params.sdf();
    let (lo, hi) = mesh.bounds()?;
    let pad = (hi - lo) * BOX_PADDING;
    let (lo, hi) = (lo - pad, hi + pad);
    // Every cloud first (a pose, its four images, their clouds), then every query.
    let seen = rig_views(&mesh, config.points, seed, groups, &what)?;
    let surface = SurfaceSampler::new(&mesh)?;
    let mut qrng = stream_rng(seed, Stream::OccupancyQueries);
    let near = [Normal::new(0.0, 0.003).expect("valid"), Normal::new(0.0, 0.012).expect("valid")];
    let mut out = Vec::new();
    for RigViews { object_pose: pose, clouds } in seen {
        let mut local = Vec::with_capacity(queries);
        for i in 0..queries {
            let p = match (kind, i % 3) {
                (Queries::Training, 1) | (Queries::Training, 2) => {
                    let n = &near[i % 3 - 1];
                    surface.sample(&mut qrng).0 + Vector3::from_fn(|_, _| n.sample(&mut qrng))
                }
                _ => Point3::from(Vector3::from_fn(|a, _| qrng.random_range(lo[a]..hi[a]))),
            };
            local.push(p);
        }
        let distance: Vec<f64> = local.iter().map(|p| sdf.distance([p.x, p.y, p.z])).collect();
        let inside: Vec<f32> = distance.iter().map(|&d| if d < 0.0 { 1.0 } else { 0.0 }).collect();
        let clamped: Vec<f32> =
            distance.iter().map(|&d| (d.clamp(-SDF_CLAMP_M, SDF_CLAMP_M) / SDF_CLAMP_M) as f32).collect();
        let world: Vec<Point3<f64>> = local.iter().map(|p| pose * p).collect();
        for (fused, cloud) in clouds {
            let mean = cloud.iter().map(|p| p.coords).sum::<Vector3<f64>>() / cloud.len() as f64;
            let scaled: Vec<[f32; 3]> = cloud
                .iter()
                .map(|p| ((p.coords - mean) * POINT_SCALE as f64).map(|x| x as f32).into())
                .collect();
            out.push(OccCloud {
                family,
                fused,
                edges: edge_features(&scaled, config.encoder.k),
                points: world.iter().map(|p| (p.coords - mean).map(|x| x as f32).into()).collect(),
                inside: inside.clone(),
                sdf: clamped.clone(),
            });
        }
    }
    Ok(out)
}

/// The training clouds and the clouds the IoU is measured on (held-out shapes, or in an
/// overfit run the training clouds themselves with box-uniform points).
pub(crate) fn pretraining_clouds(config: &PretrainConfig) -> Result<(Vec<OccCloud>, Vec<OccCloud>)> {
    // (family, shape seed, held out)
    let mut jobs: Vec<(Family, u64, bool)> = Vec::new();
    for family in FAMILIES {
        if config.overfit {
            jobs.push((family, 0, false));
            jobs.push((family, 0, true));
        } else {
            let total = config.train_shapes + config.test_shapes;
            jobs.extend((0..total as u64).map(|s| (family, s, s >= config.train_shapes as u64)));
        }
    }
    let clouds: Vec<Vec<OccCloud>> = jobs
        .par_iter()
        .map(|&(family, s, test)| {
            let seed = crate::geometry::random::pretrain_shape_seed(config.seed, s, family as u64);
            let params = family.sample(s);
            if config.overfit {
                // Shape 0's fused view of its first orientation, trained on and measured on.
                let (queries, kind) = if test {
                    (config.eval_points, Queries::BoxUniform)
                } else {
                    (config.queries, Queries::Training)
                };
                let all = shape_clouds(&params, config, seed, 1, queries, kind)?;
                Ok(all.into_iter().filter(|c| c.fused).collect())
            } else if test {
                shape_clouds(&params, config, seed, 1, config.eval_points, Queries::BoxUniform)
            } else {
                shape_clouds(&params, config, seed, config.view_groups, config.queries, Queries::Training)
            }
        })
        .collect::<Result<_>>()?;
    let (mut train, mut test) = (Vec::new(), Vec::new());
    for (&(_, _, held_out), c) in jobs.iter().zip(clouds) {
        if held_out { test.extend(c) } else { train.extend(c) }
    }
    Ok((train, test))
}

/// What the decoder answers for a batch of queries, beside what it should.
pub(crate) struct Decoded {
    pub(crate) logits: Tensor,
    pub(crate) labels: Tensor,
    /// The second head's predicted clamped signed distances and the true ones.
    pub(crate) sdf: Option<(Tensor, Tensor)>,
}

/// The training clouds of each family (index of [`FAMILIES`]): all of them, and by kind.
pub(crate) struct Pools<'a> {
    pub(crate) all: Vec<Vec<&'a OccCloud>>,
    pub(crate) fused: Vec<Vec<&'a OccCloud>>,
    pub(crate) single: Vec<Vec<&'a OccCloud>>,
}

impl<'a> Pools<'a> {
    pub(crate) fn new(train: &'a [OccCloud]) -> Self {
        let of = |keep: &dyn Fn(&OccCloud) -> bool| -> Vec<Vec<&'a OccCloud>> {
            (0..FAMILIES.len()).map(|f| train.iter().filter(|c| c.family == f && keep(c)).collect()).collect()
        };
        Pools { all: of(&|_| true), fused: of(&|c| c.fused), single: of(&|c| !c.fused) }
    }

    /// A step's `batch` clouds, from each family in turn, or with `family_batch` that many of
    /// each family (in family order): with `fused_share`, a fused cloud with that probability
    /// where the family has both kinds (each pool drawn uniformly); without, any of the family's
    /// clouds alike.
    pub(crate) fn draw(
        &self,
        batch: usize,
        family_batch: Option<[usize; 3]>,
        fused_share: Option<f64>,
        rng: &mut impl Rng,
    ) -> Vec<&'a OccCloud> {
        let families: Vec<usize> = match family_batch {
            Some(counts) => (0..counts.len()).flat_map(|f| std::iter::repeat_n(f, counts[f])).collect(),
            None => (0..batch).map(|i| i % self.all.len()).collect(),
        };
        families
            .into_iter()
            .map(|f| {
                let pool = match fused_share {
                    Some(share) if !self.fused[f].is_empty() && !self.single[f].is_empty() => {
                        if rng.random_bool(share) { &self.fused[f] } else { &self.single[f] }
                    }
                    _ => &self.all[f],
                };
                pool[rng.random_range(0..pool.len())]
            })
            .collect()
    }
}
