//! A depth-noise model of a time-of-flight camera (the real-system protocol's Azure Kinect):
//! every parameter named, each with its source, each settable to zero, every draw seeded.
//!
//! What a ToF depth image gets wrong, and where each default comes from:
//! - axial noise, growing with depth: sigma(d) = `axial_sigma_m + axial_sigma_per_m2 * d^2`.
//!   Toelgyessy et al., "Evaluation of the Azure Kinect and Its Comparison to Kinect V1 and
//!   Kinect V2" (Sensors 21(2), 2021), measure a standard deviation of about 1-2 mm at 1 m in the
//!   narrow field of view; 0.5 mm + 1 mm/m^2 gives 1.3 mm at the rig's 0.9 m and 1.5 mm at 1 m.
//! - lateral noise: the depth of a pixel comes from a point a little off its centre (a Gaussian
//!   of `lateral_sigma_px`), which blurs edges; Nguyen, Izadi and Lovell ("Modeling Kinect Sensor
//!   Noise for Improved 3D Reconstruction and Tracking", 3DIMPVT 2012) measure 0.8 px for the
//!   Kinect; a ToF sensor's pixels integrate over their area: 0.5 px.
//! - flying pixels: at a depth edge a ToF pixel mixes the returns of the fore- and background and
//!   reports a depth between them (Reynolds et al., "Capturing Time-of-Flight Data with
//!   Confidence", CVPR 2011). A pixel whose 4-neighbour differs by more than `flying_edge_m` is
//!   moved, with probability `flying_probability`, to a uniform mix of its depth and the
//!   neighbour's (a pixel next to empty space stays: a mix with no return is no return).
//! - dropout at grazing angles: the return of a surface seen edge-on is too weak and the sensor
//!   invalidates it; with the angle between the ray and the surface normal past
//!   `dropout_from_deg`, the pixel is dropped with a probability rising linearly to
//!   `dropout_probability` at 90 deg (Azure Kinect's invalidation of low-signal pixels,
//!   Microsoft's "Azure Kinect DK depth camera" documentation).
//! - extrinsic error: each camera's calibrated pose is off its true pose by a small rotation
//!   (`extrinsic_rotation_deg`, a Gaussian angle about a uniform axis) and translation
//!   (`extrinsic_translation_m` a Gaussian per axis); the paper calibrated by ColoredICP, whose
//!   residuals on such rigs are a few millimetres and a few tenths of a degree. The image is
//!   rendered from the true pose and back-projected through the calibrated one, so the four
//!   cameras' clouds disagree as a real rig's do.

use nalgebra::{Translation3, Unit, UnitQuaternion, Vector3};
use rand::Rng;
use rand_distr::{Distribution, Normal, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::geometry::Pose;
use crate::{Error, Result};

/// The noise of a time-of-flight depth camera; see the module docs for each term's source.
/// [`DepthNoise::none`] is a perfect camera; the default is [`DepthNoise::azure_kinect`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DepthNoise {
    /// Axial standard deviation at depth 0 (m).
    pub axial_sigma_m: f64,
    /// Axial standard deviation's growth with depth squared (m per m^2).
    pub axial_sigma_per_m2: f64,
    /// Lateral standard deviation of where a pixel samples (pixels).
    pub lateral_sigma_px: f64,
    /// A depth step to a 4-neighbour larger than this makes an edge pixel (m).
    pub flying_edge_m: f64,
    /// Probability that an edge pixel flies to a mix of its depth and its neighbour's.
    pub flying_probability: f64,
    /// Angle of incidence (deg, 0 = head-on) from which pixels start to drop out.
    pub dropout_from_deg: f64,
    /// Probability of dropping a pixel seen at 90 deg (rising linearly from `dropout_from_deg`).
    pub dropout_probability: f64,
    /// Standard deviation of each camera's calibration error in rotation (deg).
    pub extrinsic_rotation_deg: f64,
    /// Standard deviation of each camera's calibration error in translation, per axis (m).
    pub extrinsic_translation_m: f64,
}

impl Default for DepthNoise {
    fn default() -> Self {
        DepthNoise::azure_kinect()
    }
}

/// Upper bounds that separate a camera from a unit error (a value past one is refused).
const MAX_SIGMA_M: f64 = 0.05;
const MAX_SIGMA_PER_M2: f64 = 0.05;
const MAX_LATERAL_PX: f64 = 5.0;
const MAX_ROTATION_DEG: f64 = 5.0;
const MAX_TRANSLATION_M: f64 = 0.05;

impl DepthNoise {
    /// A perfect camera: every term zero.
    pub fn none() -> Self {
        DepthNoise {
            axial_sigma_m: 0.0,
            axial_sigma_per_m2: 0.0,
            lateral_sigma_px: 0.0,
            flying_edge_m: 0.02,
            flying_probability: 0.0,
            dropout_from_deg: 75.0,
            dropout_probability: 0.0,
            extrinsic_rotation_deg: 0.0,
            extrinsic_translation_m: 0.0,
        }
    }

    /// The time-of-flight camera of the real-system protocol (module docs give the sources).
    pub fn azure_kinect() -> Self {
        DepthNoise {
            axial_sigma_m: 0.0005,
            axial_sigma_per_m2: 0.001,
            lateral_sigma_px: 0.5,
            flying_edge_m: 0.02,
            flying_probability: 0.5,
            dropout_from_deg: 75.0,
            dropout_probability: 1.0,
            extrinsic_rotation_deg: 0.2,
            extrinsic_translation_m: 0.002,
        }
    }

    /// Whether every term is off.
    pub fn is_none(&self) -> bool {
        self.axial_sigma_m == 0.0
            && self.axial_sigma_per_m2 == 0.0
            && self.lateral_sigma_px == 0.0
            && self.flying_probability == 0.0
            && self.dropout_probability == 0.0
            && self.extrinsic_rotation_deg == 0.0
            && self.extrinsic_translation_m == 0.0
    }

    /// Checks every parameter for sense; the error names it, its value and its range.
    pub fn check(&self) -> Result<()> {
        let ranges: [(&str, f64, (f64, f64), &str); 9] = [
            ("axial_sigma_m", self.axial_sigma_m, (0.0, MAX_SIGMA_M), "m"),
            ("axial_sigma_per_m2", self.axial_sigma_per_m2, (0.0, MAX_SIGMA_PER_M2), "1/m"),
            ("lateral_sigma_px", self.lateral_sigma_px, (0.0, MAX_LATERAL_PX), "px"),
            ("flying_edge_m", self.flying_edge_m, (1e-4, 1.0), "m"),
            ("flying_probability", self.flying_probability, (0.0, 1.0), ""),
            ("dropout_from_deg", self.dropout_from_deg, (0.0, 90.0), "deg"),
            ("dropout_probability", self.dropout_probability, (0.0, 1.0), ""),
            ("extrinsic_rotation_deg", self.extrinsic_rotation_deg, (0.0, MAX_ROTATION_DEG), "deg"),
            ("extrinsic_translation_m", self.extrinsic_translation_m, (0.0, MAX_TRANSLATION_M), "m"),
        ];
        for (name, v, range, unit) in ranges {
            Error::within(
                format!("depth noise setting {name}"),
                v,
                range,
                unit,
                "a depth camera's noise is millimetres and tenths of a degree",
            )?;
        }
        Ok(())
    }

    /// The axial standard deviation at depth `d_m` (m).
    pub fn axial_sigma_at(&self, d_m: f64) -> f64 {
        self.axial_sigma_m + self.axial_sigma_per_m2 * d_m * d_m
    }

    /// The probability that a pixel seen at `incidence_rad` from its normal drops out.
    pub fn dropout_at(&self, incidence_rad: f64) -> f64 {
        let from = self.dropout_from_deg.to_radians();
        let span = std::f64::consts::FRAC_PI_2 - from;
        if incidence_rad <= from || self.dropout_probability == 0.0 {
            return 0.0;
        }
        if span <= 0.0 {
            return self.dropout_probability;
        }
        (self.dropout_probability * (incidence_rad - from) / span).min(self.dropout_probability)
    }

    /// A camera's calibrated pose: `truth` moved by a calibration error drawn from `rng` (the
    /// identity when the extrinsic terms are zero; the draws are taken either way, so the rest
    /// of a render's stream does not depend on them).
    pub fn calibrated<R: Rng + ?Sized>(&self, truth: &Pose, rng: &mut R) -> Pose {
        let axis: Vector3<f64> = Vector3::from_fn(|_, _| StandardNormal.sample(rng));
        let angle: f64 = StandardNormal.sample(rng);
        let shift: Vector3<f64> = Vector3::from_fn(|_, _| StandardNormal.sample(rng));
        let rotation = Unit::try_new(axis, 1e-12)
            .map(|a| UnitQuaternion::from_axis_angle(&a, angle * self.extrinsic_rotation_deg.to_radians()))
            .unwrap_or_else(UnitQuaternion::identity);
        let error = Pose::from_parts(Translation3::from(shift * self.extrinsic_translation_m), rotation);
        truth * error
    }

    /// Applies the per-pixel terms that act on a rendered image: dropout by `incidence` (rad,
    /// per pixel; NaN where nothing was hit), axial noise, then flying pixels. `depth` is
    /// row-major, `width` wide; 0 is no return. Draws from `rng` in pixel order.
    pub fn corrupt<R: Rng + ?Sized>(
        &self,
        depth: &mut [f32],
        incidence: &[f32],
        width: usize,
        rng: &mut R,
    ) -> Result<()> {
        self.check()?;
        if incidence.len() != depth.len() || width == 0 || !depth.len().is_multiple_of(width) {
            return Err(Error::invalid(
                "depth image to corrupt",
                format!("{} depths, {} incidences, width {width}", depth.len(), incidence.len()),
            ));
        }
        let unit = Normal::new(0.0f64, 1.0).map_err(Error::external("depth noise"))?;
        for (d, a) in depth.iter_mut().zip(incidence) {
            if *d <= 0.0 {
                continue;
            }
            let p = self.dropout_at(*a as f64);
            if p > 0.0 && rng.random::<f64>() < p {
                *d = 0.0;
                continue;
            }
            let sigma = self.axial_sigma_at(*d as f64);
            if sigma > 0.0 {
                *d = ((*d as f64) + sigma * unit.sample(rng)).max(1e-4) as f32;
            }
        }
        if self.flying_probability > 0.0 {
            let clean = depth.to_vec();
            let height = depth.len() / width;
            for v in 0..height {
                for u in 0..width {
                    let i = v * width + u;
                    let d = clean[i];
                    if d <= 0.0 {
                        continue;
                    }
                    // The neighbour across the largest step (one with a return).
                    let mut far: Option<f32> = None;
                    let neighbours = [
                        (u > 0).then(|| i - 1),
                        (u + 1 < width).then(|| i + 1),
                        (v > 0).then(|| i - width),
                        (v + 1 < height).then(|| i + width),
                    ];
                    for n in neighbours.into_iter().flatten() {
                        let e = clean[n];
                        if e > 0.0
                            && (e - d).abs() as f64 > self.flying_edge_m
                            && far.is_none_or(|f| (e - d).abs() > (f - d).abs())
                        {
                            far = Some(e);
                        }
                    }
                    if let Some(e) = far
                        && rng.random::<f64>() < self.flying_probability
                    {
                        let t: f32 = rng.random();
                        depth[i] = d + t * (e - d);
                    }
                }
            }
        }
        Ok(())
    }

    /// The sub-pixel offset (pixels) at which one pixel samples the scene.
    pub fn lateral_offset<R: Rng + ?Sized>(&self, rng: &mut R) -> (f64, f64) {
        if self.lateral_sigma_px == 0.0 {
            return (0.0, 0.0);
        }
        let (a, b): (f64, f64) = (StandardNormal.sample(rng), StandardNormal.sample(rng));
        (a * self.lateral_sigma_px, b * self.lateral_sigma_px)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_perfect_camera_changes_nothing_and_the_kinect_adds_its_axial_sigma() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut depth = vec![0.9f32; 20_000];
        let incidence = vec![0.0f32; depth.len()];
        DepthNoise::none().corrupt(&mut depth, &incidence, 200, &mut rng).unwrap();
        assert!(depth.iter().all(|d| *d == 0.9));
        let noise = DepthNoise { flying_probability: 0.0, ..DepthNoise::azure_kinect() };
        noise.corrupt(&mut depth, &incidence, 200, &mut rng).unwrap();
        let n = depth.len() as f64;
        let mean = depth.iter().map(|d| *d as f64).sum::<f64>() / n;
        let sd = (depth.iter().map(|d| (*d as f64 - mean).powi(2)).sum::<f64>() / n).sqrt();
        let want = noise.axial_sigma_at(0.9);
        assert!((mean - 0.9).abs() < 1e-4, "mean {mean}");
        assert!((sd / want - 1.0).abs() < 0.03, "sd {sd} against {want}");
    }

    #[test]
    fn grazing_pixels_drop_and_edge_pixels_fly_between_their_depths() {
        let noise = DepthNoise { axial_sigma_m: 0.0, axial_sigma_per_m2: 0.0, ..DepthNoise::azure_kinect() };
        assert_eq!(noise.dropout_at(60f64.to_radians()), 0.0);
        assert!((noise.dropout_at(82.5f64.to_radians()) - 0.5).abs() < 1e-9);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        // Left half at 0.5 m, right half at 1.0 m: the two columns at the step may fly.
        let (w, h) = (10usize, 400usize);
        let mut depth: Vec<f32> = (0..w * h).map(|i| if i % w < 5 { 0.5 } else { 1.0 }).collect();
        let incidence = vec![0.0f32; depth.len()];
        noise.corrupt(&mut depth, &incidence, w, &mut rng).unwrap();
        let flown = depth.iter().filter(|d| **d != 0.5 && **d != 1.0).count();
        assert!(depth.iter().all(|d| (0.5..=1.0).contains(d)));
        // Two edge columns of 400 pixels, each flies with probability 0.5.
        assert!((300..500).contains(&flown), "{flown} flew");
        let mut depth = vec![1.0f32; 1000];
        let grazing = vec![89.9f32.to_radians(); 1000];
        noise.corrupt(&mut depth, &grazing, 10, &mut rng).unwrap();
        assert!(depth.iter().filter(|d| **d == 0.0).count() > 990);
    }

    #[test]
    fn nonsense_settings_are_refused_by_name() {
        for bad in [
            DepthNoise { axial_sigma_m: -0.001, ..DepthNoise::none() },
            DepthNoise { lateral_sigma_px: f64::NAN, ..DepthNoise::none() },
            DepthNoise { flying_probability: 1.5, ..DepthNoise::none() },
            DepthNoise { extrinsic_translation_m: 2.0, ..DepthNoise::none() },
        ] {
            let e = bad.check().unwrap_err().to_string();
            assert!(e.contains("depth noise setting"), "{e}");
        }
    }
}
