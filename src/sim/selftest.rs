//! The built-in self-test scene: a free box dropped onto a plane.
//!
//! Used by `ngdf info` to prove that MuJoCo loads and steps, by the tests to check contact
//! physics, and by the `mujoco_step` bench as the small contact scene to time.

use std::time::Instant;

use nalgebra::{UnitQuaternion, Vector3};

use super::scene::{ObjKind, Scene};
use crate::Result;

/// Half the edge of the self-test box, in metres: at rest its centre is this high.
pub const BOX_HALF_EDGE_M: f64 = 0.05;

/// A 10 cm, 1 kg box released 0.3 m above a plane, tilted so that it lands on an edge and
/// tumbles before settling.
pub const FALLING_BOX_MJCF: &str = r#"
<mujoco model="ngdf-selftest-falling-box">
  <option timestep="0.002" gravity="0 0 -9.81"/>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1" friction="0.9 0.005 0.0001"/>
    <body name="box" pos="0 0 0.3" euler="0.3 0.2 0">
      <freejoint name="box_free"/>
      <geom name="box_geom" type="box" size="0.05 0.05 0.05" mass="1"/>
    </body>
  </worldbody>
</mujoco>
"#;

/// What the box did.
#[derive(Debug, Clone, Copy)]
pub struct FallingBoxOutcome {
    /// Height of the box centre at the end, in metres.
    pub final_height_m: f64,
    /// Linear speed of the box at the end, in m/s.
    pub final_speed_m_s: f64,
    /// Angle between the box axis nearest the world's z and the world's z, in radians
    /// (zero when it lies flat on a face).
    pub tilt_rad: f64,
    /// Steps taken.
    pub steps: usize,
    /// Simulated time, in seconds.
    pub sim_time_s: f64,
    /// Steps per second of wall-clock time on this thread.
    pub steps_per_s: f64,
}

/// Loads the self-test scene.
pub fn falling_box_scene() -> Result<Scene> {
    Scene::from_xml_str(FALLING_BOX_MJCF, "built-in falling-box scene")
}

/// Drops the box and steps `steps` times.
pub fn run_falling_box(scene: &Scene, steps: usize) -> Result<FallingBoxOutcome> {
    let max = crate::sim::scene::MAX_STEPS;
    crate::Error::count_within(
        "self-test steps",
        steps as u64,
        (0, max),
        crate::sim::scene::MAX_STEPS_SENSE,
    )?;
    let body = scene.id(ObjKind::Body, "box")?;
    let mut data = scene.make_data();
    let start = Instant::now();
    for _ in 0..steps {
        data.step();
    }
    let elapsed = start.elapsed().as_secs_f64();
    let [_, _, z] = data.xpos()[body];
    let qvel = data.qvel();
    let speed = Vector3::new(qvel[0], qvel[1], qvel[2]).norm();
    let [w, x, y, qz] = data.xquat()[body];
    let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, qz));
    let m = rot.to_rotation_matrix();
    // The world z in the box frame; lying on a face means one of its components is +-1.
    let up_in_box = m.matrix().row(2);
    let cos_tilt = up_in_box.iter().fold(0.0_f64, |a, c| a.max(c.abs())).min(1.0);
    Ok(FallingBoxOutcome {
        final_height_m: z,
        final_speed_m_s: speed,
        tilt_rad: cos_tilt.acos(),
        steps,
        sim_time_s: data.time(),
        steps_per_s: steps as f64 / elapsed.max(1e-12),
    })
}

impl FallingBoxOutcome {
    /// Whether the box came to rest flat on the plane: centre within 2 mm of its half-edge,
    /// speed under 1 mm/s, lying within 1 degree of a face. An error says which failed.
    pub fn check(&self) -> Result<()> {
        let mut faults = Vec::new();
        if (self.final_height_m - BOX_HALF_EDGE_M).abs() > 2e-3 {
            faults.push(format!(
                "box centre at z = {:.4} m, expected {:.4} +- 0.002 m",
                self.final_height_m, BOX_HALF_EDGE_M
            ));
        }
        if self.final_speed_m_s.is_nan() || self.final_speed_m_s > 1e-3 {
            faults.push(format!("box still moving at {:.2e} m/s", self.final_speed_m_s));
        }
        if self.tilt_rad.is_nan() || self.tilt_rad > 1f64.to_radians() {
            faults.push(format!("box tilted {:.2} deg off a face", self.tilt_rad.to_degrees()));
        }
        if faults.is_empty() {
            Ok(())
        } else {
            Err(crate::Error::invalid(
                format!("falling-box outcome after {} steps", self.steps),
                faults.join("; "),
            ))
        }
    }
}
