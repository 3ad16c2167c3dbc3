//! The shaking trial's parameters ([`ShakeOptions`]: the motions, the hold rule, the hand's
//! limits and contact model) and how its commands are shaped ([`CommandProfile`]).

use crate::sim::hand::HandPhysics;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// How the commanded hand motion is shaped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandProfile {
    /// Each leg from its start to its end along a half cosine (zero velocity at both ends),
    /// legs fixed relative to the rest pose.
    #[default]
    HalfCosine,
    /// The original's: each leg a constant-velocity ramp by its amplitude, starting from
    /// where the hand's setpoint is when the leg begins (so a lagging hand is not snapped back).
    Ramp,
}

/// The parameters of the trial.
///
/// Defaults follow the original's protocol as its code ran it (docs/protocol.md;
/// tools/pybullet_reference/shake.py runs it in PyBullet): stage durations, constant-velocity
/// commands, a hand that lags its commands as the original's position-controlled arm did, and
/// its success rule (both fingers open more than 1 mm). Fields added after the first release
/// read, when absent from an older manifest, as the trial that wrote it ran.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShakeOptions {
    /// Time the fingers are given to close (s). The original's 0.13 s; fingers still short of
    /// the object then close on during the shakes (the command stays shut), and the close
    /// stage fails only a jaw already shut.
    pub close_s: f64,
    /// Amplitude of the linear shake along the approach axis (m).
    pub linear_m: f64,
    /// Duration of each way of the linear shake (s); the slow shake takes twice as long.
    pub linear_s: f64,
    /// Amplitude of the roll about the approach axis (rad).
    pub roll_rad: f64,
    /// Duration of each way of the roll (s).
    pub roll_s: f64,
    /// The slow linear shake's duration relative to the first.
    pub slow_factor: f64,
    /// The smallest jaw gap (sum of both finger openings, m) that still counts as holding.
    pub min_gap_m: f64,
    /// The smallest opening of each finger (m) that still counts as holding: the original's
    /// and the paper's rule, both fingers open more than 1 mm.
    #[serde(default)]
    pub min_finger_m: f64,
    /// Whether a holding grasp must also touch the object with both fingers at the end of each
    /// stage (the first release's rule; the original had none).
    #[serde(default = "yes")]
    pub require_touch: bool,
    /// Command shape (see [`CommandProfile`]).
    #[serde(default)]
    pub profile: CommandProfile,
    /// Time constant (s) of the first-order lag between the commanded hand pose and the
    /// setpoint its weld follows; 0 follows the command exactly. The original's arm moved by
    /// PyBullet position motors with gain 0.01 per 1 ms step: a lag of 0.1 s, which let the
    /// hand travel about half of each commanded shake.
    #[serde(default)]
    pub hand_lag_s: f64,
    /// Simulation timestep (s).
    #[serde(default = "first_timestep_s")]
    pub timestep_s: f64,
    /// Torsional friction of the finger pads (m): the largest torque about the contact normal
    /// per newton of normal force. A pad presses a patch; for a disc of radius a under uniform
    /// pressure the torque limit is (2/3) mu a.
    #[serde(default = "first_pad_torsion_m")]
    pub pad_torsion_m: f64,
    /// The hand's largest linear acceleration along its approach axis (m/s^2; 0: unbounded).
    /// The Panda's end effector reaches 13 m/s^2 at most (Franka's datasheet).
    #[serde(default)]
    pub hand_max_accel_m_s2: f64,
    /// The hand's largest angular acceleration about its approach axis (rad/s^2; 0:
    /// unbounded): the Panda's joint 7 reaches 20 rad/s^2 at most.
    #[serde(default)]
    pub hand_max_angular_accel_rad_s2: f64,
    /// The hand's largest speed along its approach axis (m/s; 0: unbounded): the Panda's
    /// end effector moves at 1.7 m/s at most.
    #[serde(default)]
    pub hand_max_speed_m_s: f64,
    /// The hand's largest angular speed about its approach axis (rad/s; 0: unbounded): the
    /// Panda's joint 7 turns at 2.61 rad/s at most.
    #[serde(default)]
    pub hand_max_angular_speed_rad_s: f64,
    /// The force each finger squeezes with once it meets the object (N). The Panda hand holds
    /// 70 N continuously and 140 N at most.
    #[serde(default = "first_finger_force_n")]
    pub finger_force_n: f64,
    /// MuJoCo's multi-point convex collision (`multiccd`, MuJoCo's default) for the finger and
    /// object contacts; off, each convex pair touches at one point. Off by default: against the
    /// PyBullet reference it agreed as well or better (0.912 against 0.899 on 1200 grasps) at
    /// twice the trials per second.
    #[serde(default = "yes")]
    pub multiccd: bool,
    /// MuJoCo's no-slip solver passes after each step (the first release ran 3). None by
    /// default: against the PyBullet reference dropping them moved the agreement from 0.912 to
    /// 0.917 and made a trial 10-35% faster.
    #[serde(default = "first_noslip_iterations")]
    pub noslip_iterations: u32,
    /// End a trial at the first step its fingers break the success rule, instead of at the
    /// end of the stage: a jaw shut on nothing does not reopen, so the label is the same, in
    /// a fraction of the steps.
    #[serde(default)]
    pub early_exit: bool,
}

fn yes() -> bool {
    true
}

fn first_timestep_s() -> f64 {
    0.002
}

fn first_pad_torsion_m() -> f64 {
    0.01
}

fn first_noslip_iterations() -> u32 {
    3
}

fn first_finger_force_n() -> f64 {
    70.0
}

impl Default for ShakeOptions {
    fn default() -> Self {
        let hand = HandPhysics::default();
        ShakeOptions {
            close_s: 0.13,
            linear_m: 0.15,
            linear_s: 0.15,
            roll_rad: std::f64::consts::PI,
            roll_s: 0.15,
            slow_factor: 2.0,
            min_gap_m: 0.001,
            min_finger_m: 0.001,
            require_touch: false,
            profile: CommandProfile::Ramp,
            hand_lag_s: 0.1,
            timestep_s: hand.timestep_s,
            pad_torsion_m: hand.pad_torsion_m,
            finger_force_n: hand.finger_force_n,
            hand_max_accel_m_s2: 13.0,
            hand_max_angular_accel_rad_s2: 20.0,
            hand_max_speed_m_s: 1.7,
            hand_max_angular_speed_rad_s: 2.61,
            early_exit: true,
            multiccd: hand.multiccd,
            noslip_iterations: hand.noslip_iterations,
        }
    }
}

impl ShakeOptions {
    /// The trial of the first release (half-cosine commands tracked exactly, 0.3 s to close,
    /// contact with both fingers required), kept to compare with.
    pub fn first_release() -> Self {
        ShakeOptions {
            close_s: 0.3,
            min_finger_m: 0.0,
            require_touch: true,
            profile: CommandProfile::HalfCosine,
            hand_lag_s: 0.0,
            timestep_s: first_timestep_s(),
            pad_torsion_m: first_pad_torsion_m(),
            early_exit: false,
            multiccd: true,
            noslip_iterations: first_noslip_iterations(),
            hand_max_accel_m_s2: 0.0,
            hand_max_angular_accel_rad_s2: 0.0,
            hand_max_speed_m_s: 0.0,
            hand_max_angular_speed_rad_s: 0.0,
            ..ShakeOptions::default()
        }
    }

    /// An error naming the first parameter outside its range of sense, with the value and the
    /// range (each range holds the original's value and the first release's).
    pub fn check(&self) -> Result<()> {
        let stage = "the trial's stages last milliseconds to seconds";
        let ranges: [SenseRange; 16] = [
            ("close_s", self.close_s, (0.01, 5.0), "s", stage),
            ("linear_m", self.linear_m, (0.001, 1.0), "m", "the original shakes 0.15 m"),
            ("linear_s", self.linear_s, (0.01, 5.0), "s", stage),
            ("roll_rad", self.roll_rad, (0.01, std::f64::consts::TAU), "rad", "at most a full turn"),
            ("roll_s", self.roll_s, (0.01, 5.0), "s", stage),
            ("slow_factor", self.slow_factor, (0.1, 10.0), "", "the original's second shake is 2x slower"),
            ("min_gap_m", self.min_gap_m, (1e-5, 0.08), "m", "the jaw opens 0.08 m"),
            ("min_finger_m", self.min_finger_m, (0.0, 0.04), "m", "a finger travels 0.04 m"),
            (
                "timestep_s",
                self.timestep_s,
                (1e-5, 0.01),
                "s",
                "above 0.01 s the finger contact would not resolve",
            ),
            ("finger_force_n", self.finger_force_n, (0.1, 1000.0), "N", "the Panda's fingers push 20-100 N"),
            ("hand_lag_s", self.hand_lag_s, (0.0, 1.0), "s", "the original's servo lag is 0.1 s"),
            (
                "pad_torsion_m",
                self.pad_torsion_m,
                (0.0, 0.05),
                "m",
                "a torsional contact patch, the pad's size",
            ),
            (
                "hand_max_accel_m_s2",
                self.hand_max_accel_m_s2,
                (0.0, 1000.0),
                "m/s^2",
                "0: no limit; the Panda's 13 m/s^2",
            ),
            (
                "hand_max_angular_accel_rad_s2",
                self.hand_max_angular_accel_rad_s2,
                (0.0, 1000.0),
                "rad/s^2",
                "0: no limit; the Panda's 20 rad/s^2",
            ),
            (
                "hand_max_speed_m_s",
                self.hand_max_speed_m_s,
                (0.0, 100.0),
                "m/s",
                "0: no limit; the Panda's 1.7 m/s",
            ),
            (
                "hand_max_angular_speed_rad_s",
                self.hand_max_angular_speed_rad_s,
                (0.0, 100.0),
                "rad/s",
                "0: no limit; the Panda's 2.61 rad/s",
            ),
        ];
        for (name, value, range, unit, sense) in ranges {
            Error::within(format!("shake parameter {name}"), value, range, unit, sense)?;
        }
        Ok(())
    }
}

/// A parameter's name, value, range of sense, unit and what the range is.
type SenseRange = (&'static str, f64, (f64, f64), &'static str, &'static str);

impl ShakeOptions {
    /// The hand's contact model of this trial (the grasps are then held the way their labels
    /// were made).
    pub fn hand_physics(&self) -> HandPhysics {
        HandPhysics {
            timestep_s: self.timestep_s,
            multiccd: self.multiccd,
            noslip_iterations: self.noslip_iterations,
            pad_torsion_m: self.pad_torsion_m,
            finger_force_n: self.finger_force_n,
        }
    }
}
