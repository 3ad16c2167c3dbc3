//! The Panda hand's contact model in a MuJoCo scene: the timestep, multi-point convex
//! collision, the no-slip passes, the pads' torsional friction and the finger force. The
//! shaking trial that labels grasps (`grasps::shake`) sets it from its parameters, and the
//! arm's execution of a plan (`sim::execute`) sets the default's, so that a grasp is held the
//! way its label was made.

use super::Scene;
use super::scene::ObjKind;
use crate::Result;

/// Radius (m) of the disc of the same area as a pad's face (17.5 x 18.5 mm, docs/protocol.md).
pub const PAD_PATCH_RADIUS_M: f64 = 0.0101;

/// The hand's contact model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandPhysics {
    /// The simulation timestep (s).
    pub timestep_s: f64,
    /// MuJoCo's multi-point convex collision (`multiccd`).
    pub multiccd: bool,
    /// MuJoCo's no-slip solver passes (0: off).
    pub noslip_iterations: u32,
    /// The pads' torsional friction coefficient (m).
    pub pad_torsion_m: f64,
    /// Each finger's force (N).
    pub finger_force_n: f64,
}

impl Default for HandPhysics {
    fn default() -> Self {
        HandPhysics {
            timestep_s: 0.002,
            multiccd: false,
            noslip_iterations: 0,
            // (2/3) mu a with the pads' mu = 1.0.
            pad_torsion_m: 2.0 / 3.0 * PAD_PATCH_RADIUS_M,
            finger_force_n: crate::robot::panda::FINGER_FORCE_N,
        }
    }
}

impl HandPhysics {
    /// Gives a scene holding the Panda hand (floating, or on the arm) this contact model.
    pub fn apply(&self, scene: &mut Scene) -> Result<()> {
        scene.set_timestep(self.timestep_s)?;
        scene.set_multiccd(self.multiccd);
        scene.set_noslip_iterations(self.noslip_iterations);
        for pad in ["left_pad", "right_pad"] {
            let g = scene.id(ObjKind::Geom, pad)?;
            let mut friction = scene.model().geom_friction()[g];
            friction[1] = self.pad_torsion_m;
            scene.set_geom_friction(g, friction)?;
        }
        // The drive pulls the tendon (the mean of both openings): twice each finger's force.
        let drive = scene.id(ObjKind::Actuator, "fingers")?;
        scene.set_actuator_forcerange(drive, [-2.0 * self.finger_force_n, 2.0 * self.finger_force_n])
    }
}
