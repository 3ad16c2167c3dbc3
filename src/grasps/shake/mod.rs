//! The shaking trial that labels a grasp: the floating Panda hand of mjcf/hand.xml closes on
//! the object, then shakes it along and about its approach axis (docs/protocol.md).
//!
//! Gravity is off and the hand is held in space by its mocap weld; the object is placed so that
//! the grasp (the hand's pose in the object frame) coincides with the hand. Stages, stopping at
//! the first failure:
//! 1. close the fingers ([`ShakeOptions::close_s`]);
//! 2. linear shake: 0.15 m along the approach axis and back, 0.15 s each way;
//! 3. rotational shake: roll 180 deg about the approach axis and back, 0.15 s each way;
//! 4. the linear shake again at half speed.
//!
//! After each stage the grasp holds if both fingers are still open by more than 1 mm (the
//! original's rule; [`ShakeOptions::require_touch`] adds the first release's "and touching both
//! fingers"). The commands are the original's: each leg a constant-velocity ramp from where the
//! hand is. The hand follows them as a real arm does: the original's lag (its position motors
//! made a first-order lag of 0.1 s, [`ShakeOptions::hand_lag_s`]) within the Panda's speed and
//! acceleration limits. It travels about 0.095 m of each linear shake and 0.45 rad of the roll,
//! where the first release's stiff weld snapped a 0.5 kg object through 180 deg in 0.15 s (and
//! the original's arm, at over 1000 rad/s^2, through 1.5 rad). The trial can record the hand's
//! actual path, and tests check its amplitudes, speeds and accelerations.
//!
//! The defaults were checked against the original's protocol run in PyBullet
//! (tools/pybullet_reference/): each choice kept only where the labels agreed as well or
//! better, never tuned to one object.
//!
//! Every physical parameter in force (the hand's and the object's from the MJCF, the solver's,
//! the trial's) is read back from the compiled model by [`ShakeScene::physical_parameters`]
//! and stored with every grasp table.

use mujoco_rs::prelude::{MjData, MjModel};
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::geometry::Pose;
use crate::geometry::pose::{from_pos_quat_wxyz, to_pos_quat_wxyz};
use crate::objects::asset::ObjectAsset;
use crate::robot::panda::FINGER_MAX_OPENING_M;
use crate::sim::Scene;
use crate::sim::arm::body_pose;
use crate::sim::mjcf::add_sections;
use crate::sim::scene::ObjKind;
use crate::{Error, Result};

mod options;

pub use options::{CommandProfile, ShakeOptions};

/// A finger holds the object at the end of a stage if it touched it in any of the stage's last
/// this many steps (40 ms): a squeezed contact chatters, and one step without it is not a drop.
pub const HOLD_WINDOW_STEPS: usize = 20;

/// The hand's setpoint along and about its approach axis as it follows the command: a
/// first-order lag (exact for a constant command over one step) whose velocity changes no faster
/// than the hand can accelerate, and stays within its speed.
struct HandSetpoint {
    alpha: f64,
    dt: f64,
    /// The largest change of the velocity per step, along and about the axis.
    dv_max: [f64; 2],
    v_max: [f64; 2],
    velocity: [f64; 2],
    setpoint: [f64; 2],
}

impl HandSetpoint {
    fn new(p: &ShakeOptions, dt: f64) -> Self {
        HandSetpoint {
            alpha: if p.hand_lag_s > 0.0 { 1.0 - (-dt / p.hand_lag_s).exp() } else { 1.0 },
            dt,
            dv_max: [p.hand_max_accel_m_s2 * dt, p.hand_max_angular_accel_rad_s2 * dt],
            v_max: [p.hand_max_speed_m_s, p.hand_max_angular_speed_rad_s],
            velocity: [0.0; 2],
            setpoint: [0.0; 2],
        }
    }

    /// One step towards `command`.
    fn follow(&mut self, command: &[f64; 2]) {
        let (alpha, dt) = (self.alpha, self.dt);
        #[allow(clippy::needless_range_loop)] // the two axes index five arrays alike
        for k in 0..2 {
            // The lag's velocity, reached no faster than the hand can accelerate.
            let wanted = alpha * (command[k] - self.setpoint[k]) / dt;
            let dv = wanted - self.velocity[k];
            self.velocity[k] +=
                if self.dv_max[k] > 0.0 { dv.clamp(-self.dv_max[k], self.dv_max[k]) } else { dv };
            if self.v_max[k] > 0.0 {
                self.velocity[k] = self.velocity[k].clamp(-self.v_max[k], self.v_max[k]);
            }
            self.setpoint[k] += self.velocity[k] * dt;
        }
    }
}

/// The stages of the trial, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Closing the fingers.
    Close,
    /// The linear shake along the approach axis.
    Linear,
    /// The roll about the approach axis.
    Roll,
    /// The linear shake at half speed.
    SlowLinear,
}

impl Stage {
    /// All stages, in trial order.
    pub const ALL: [Stage; 4] = [Stage::Close, Stage::Linear, Stage::Roll, Stage::SlowLinear];

    /// Its name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Close => "close",
            Stage::Linear => "linear",
            Stage::Roll => "roll",
            Stage::SlowLinear => "slow_linear",
        }
    }

    /// The stage called `name` (as [`Stage::name`] writes it).
    pub fn from_name(name: &str) -> Result<Stage> {
        Stage::ALL.into_iter().find(|s| s.name() == name).ok_or_else(|| {
            Error::invalid(format!("trial stage {name:?}"), "is not close, linear, roll or slow_linear")
        })
    }
}

/// What a trial found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialOutcome {
    /// Whether the grasp held through every stage.
    pub success: bool,
    /// The stage that failed (`None` on success).
    pub failed_stage: Option<Stage>,
    /// The jaw gap (sum of both finger openings, m) when the trial ended.
    pub final_gap_m: f64,
    /// Steps simulated.
    pub steps: usize,
}

/// One step of a recorded trial: the commanded and the actual hand pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceStep {
    /// Simulated time (s).
    pub time_s: f64,
    /// The stage being run.
    pub stage: Stage,
    /// Where the mocap target was (world).
    pub target: Pose,
    /// Where the hand actually was (world).
    pub hand: Pose,
    /// The object's pose (world).
    pub object: Pose,
    /// The jaw gap (m).
    pub gap_m: f64,
}

/// One leg of a stage: the hand's command moves along or about its approach axis (relative to
/// the rest pose), or stands still.
#[derive(Debug, Clone, Copy)]
enum Motion {
    /// Translation along the hand's approach axis (m).
    Approach { from: f64, to: f64, duration_s: f64 },
    /// Rotation about the hand's approach axis (rad).
    Roll { from: f64, to: f64, duration_s: f64 },
    /// Standing still.
    Hold { duration_s: f64 },
}

impl Motion {
    fn duration_s(&self) -> f64 {
        match *self {
            Motion::Approach { duration_s, .. }
            | Motion::Roll { duration_s, .. }
            | Motion::Hold { duration_s } => duration_s,
        }
    }

    /// The axis it moves (0: along, 1: about the approach axis) and the command at fraction `u`
    /// (0..1) of the leg, given where the setpoint was when the leg began (`base`).
    fn command(&self, profile: CommandProfile, u: f64, base: [f64; 2]) -> Option<(usize, f64)> {
        let value = |axis: usize, from: f64, to: f64| match profile {
            CommandProfile::HalfCosine => from + (to - from) * 0.5 * (1.0 - (std::f64::consts::PI * u).cos()),
            CommandProfile::Ramp => base[axis] + (to - from) * u,
        };
        match *self {
            Motion::Approach { from, to, .. } => Some((0, value(0, from, to))),
            Motion::Roll { from, to, .. } => Some((1, value(1, from, to))),
            Motion::Hold { .. } => None,
        }
    }
}

/// The hand target for a setpoint (m along, rad about the approach axis) from the rest pose.
fn offset_pose(setpoint: [f64; 2]) -> Pose {
    Pose::from_parts(
        Translation3::new(0.0, 0.0, setpoint[0]),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), setpoint[1]),
    )
}

/// The hand and one object as a MuJoCo scene for shaking trials; immutable, shared by every
/// worker, each with its own state from [`ShakeScene::make_data`].
pub struct ShakeScene {
    scene: Scene,
    params: ShakeOptions,
    rest: Pose,
    hand_qpos: usize,
    finger_qpos: [usize; 2],
    object_qpos: usize,
    object_body: usize,
    finger_bodies: [usize; 2],
    hand_body: usize,
    finger_actuator: usize,
    pad_geoms: [usize; 2],
}

impl std::fmt::Debug for ShakeScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShakeScene").field("scene", &self.scene).field("params", &self.params).finish()
    }
}

impl ShakeScene {
    /// The floating hand with `asset` beside it.
    pub fn new(asset: &ObjectAsset, params: ShakeOptions) -> Result<Self> {
        params.check()?;
        // The object starts far from the hand; every trial places it.
        let (asset_xml, body_xml) = asset.to_mjcf(&Pose::translation(0.0, 0.0, -1.0))?;
        let xml = add_sections(&crate::sim::mjcf::hand_scene_xml_with(&body_xml)?, &asset_xml)?;
        let name = &asset.manifest.name;
        let mut scene = Scene::from_xml_str(&xml, &format!("shaking scene of object {name}"))?;
        if scene.gravity() != [0.0; 3] {
            return Err(Error::invalid("shaking scene", "gravity must be off (mjcf/hand.xml)"));
        }
        params.hand_physics().apply(&mut scene)?;
        let m = scene.model();
        let qpos_of =
            |joint: &str| -> Result<usize> { Ok(m.jnt_qposadr()[scene.id(ObjKind::Joint, joint)?] as usize) };
        let target = scene.id(ObjKind::Body, "hand_target")?;
        let p = m.body_pos()[target];
        let q = m.body_quat()[target];
        let rest = from_pos_quat_wxyz("hand_target", p, q)?;
        Ok(ShakeScene {
            hand_qpos: qpos_of("hand_free")?,
            finger_qpos: [qpos_of("finger_joint1")?, qpos_of("finger_joint2")?],
            object_qpos: qpos_of(&format!("{name}_free"))?,
            object_body: scene.id(ObjKind::Body, name)?,
            finger_bodies: [
                scene.id(ObjKind::Body, "left_finger")?,
                scene.id(ObjKind::Body, "right_finger")?,
            ],
            hand_body: scene.id(ObjKind::Body, "hand")?,
            finger_actuator: scene.id(ObjKind::Actuator, "fingers")?,
            pad_geoms: [scene.id(ObjKind::Geom, "left_pad")?, scene.id(ObjKind::Geom, "right_pad")?],
            rest,
            params,
            scene,
        })
    }

    /// The trial's parameters.
    pub fn options(&self) -> &ShakeOptions {
        &self.params
    }

    /// The MuJoCo scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Where the hand rests in the world during a trial.
    pub fn rest_pose(&self) -> Pose {
        self.rest
    }

    /// A fresh simulation state for one worker.
    pub fn make_data(&self) -> MjData<&MjModel> {
        self.scene.make_data()
    }

    /// Every physical parameter of the trial as (name, value), read from the compiled model:
    /// solver, hand, pads, finger drive, object, and the trial's own.
    pub fn physical_parameters(&self) -> Vec<(String, f64)> {
        let m = self.scene.model();
        let opt = &m.ffi().opt;
        let pad = self.pad_geoms[0];
        let obj_geom = (0..m.ffi().ngeom as usize)
            .find(|&g| m.geom_bodyid()[g] as usize == self.object_body)
            .expect("an object body has geoms");
        let mut v: Vec<(String, f64)> = vec![
            ("solver.timestep_s".into(), opt.timestep),
            ("solver.integrator (0 euler, 1 rk4, 2 implicit, 3 implicitfast)".into(), opt.integrator as f64),
            ("solver.cone (0 pyramidal, 1 elliptic)".into(), opt.cone as f64),
            ("solver.impratio".into(), opt.impratio),
            ("solver.noslip_iterations".into(), opt.noslip_iterations as f64),
            ("solver.iterations".into(), opt.iterations as f64),
            (
                "solver.multiccd (0 off, 1 on)".into(),
                ((opt.disableflags & mujoco_rs::mujoco_c::mjtDisableBit::mjDSBL_MULTICCD as i32) == 0) as u8
                    as f64,
            ),
            ("gravity_z_m_s2".into(), opt.gravity[2]),
            ("hand.mass_kg".into(), m.body_mass()[self.hand_body]),
            ("finger.mass_kg".into(), m.body_mass()[self.finger_bodies[0]]),
            ("pad.friction_slide".into(), m.geom_friction()[pad][0]),
            ("pad.friction_torsion".into(), m.geom_friction()[pad][1]),
            ("pad.solref_timeconst_s".into(), m.geom_solref()[pad][0]),
            ("pad.priority".into(), m.geom_priority()[pad] as f64),
            ("finger_drive.kp_n_per_m".into(), m.actuator_gainprm()[self.finger_actuator][0]),
            ("finger_drive.kv_n_s_per_m".into(), -m.actuator_biasprm()[self.finger_actuator][2]),
            (
                "finger_drive.force_limit_n (tendon, both fingers)".into(),
                m.actuator_forcerange()[self.finger_actuator][1],
            ),
            ("object.mass_kg".into(), m.body_mass()[self.object_body]),
            ("object.friction_slide".into(), m.geom_friction()[obj_geom][0]),
            (
                "object.geoms".into(),
                (0..m.ffi().ngeom as usize)
                    .filter(|&g| m.geom_bodyid()[g] as usize == self.object_body)
                    .count() as f64,
            ),
        ];
        let p = &self.params;
        v.extend([
            ("trial.close_s".into(), p.close_s),
            ("trial.linear_m".into(), p.linear_m),
            ("trial.linear_s".into(), p.linear_s),
            ("trial.roll_rad".into(), p.roll_rad),
            ("trial.roll_s".into(), p.roll_s),
            ("trial.slow_factor".into(), p.slow_factor),
            ("trial.min_gap_m".into(), p.min_gap_m),
            ("trial.min_finger_m".into(), p.min_finger_m),
            ("trial.require_touch (0 no, 1 yes)".into(), p.require_touch as u8 as f64),
            (
                "trial.profile (0 half cosine, 1 ramp from the setpoint)".into(),
                match p.profile {
                    CommandProfile::HalfCosine => 0.0,
                    CommandProfile::Ramp => 1.0,
                },
            ),
            ("trial.hand_lag_s".into(), p.hand_lag_s),
            ("trial.early_exit (0 no, 1 yes)".into(), p.early_exit as u8 as f64),
            ("trial.hand_max_accel_m_s2 (0 unbounded)".into(), p.hand_max_accel_m_s2),
            ("trial.hand_max_angular_accel_rad_s2 (0 unbounded)".into(), p.hand_max_angular_accel_rad_s2),
            ("trial.hand_max_speed_m_s (0 unbounded)".into(), p.hand_max_speed_m_s),
            ("trial.hand_max_angular_speed_rad_s (0 unbounded)".into(), p.hand_max_angular_speed_rad_s),
            ("trial.finger_force_n".into(), p.finger_force_n),
        ]);
        v
    }

    fn stage_motions(&self, stage: Stage) -> Vec<Motion> {
        let p = &self.params;
        match stage {
            Stage::Close => vec![Motion::Hold { duration_s: p.close_s }],
            Stage::Linear | Stage::SlowLinear => {
                let t = if stage == Stage::Linear { p.linear_s } else { p.linear_s * p.slow_factor };
                vec![
                    Motion::Approach { from: 0.0, to: p.linear_m, duration_s: t },
                    Motion::Approach { from: p.linear_m, to: 0.0, duration_s: t },
                ]
            }
            Stage::Roll => vec![
                Motion::Roll { from: 0.0, to: p.roll_rad, duration_s: p.roll_s },
                Motion::Roll { from: p.roll_rad, to: 0.0, duration_s: p.roll_s },
            ],
        }
    }

    /// Runs the trial of `grasp` (the hand's pose in the object frame) on `data`, which is
    /// reset first: the outcome depends on the grasp alone, never on earlier trials.
    pub fn run(&self, data: &mut MjData<&MjModel>, grasp: &Pose) -> Result<TrialOutcome> {
        self.run_inner(data, grasp, None)
    }

    /// [`ShakeScene::run`], recording every step.
    pub fn run_traced(
        &self,
        data: &mut MjData<&MjModel>,
        grasp: &Pose,
    ) -> Result<(TrialOutcome, Vec<TraceStep>)> {
        let mut trace = Vec::new();
        let outcome = self.run_inner(data, grasp, Some(&mut trace))?;
        Ok((outcome, trace))
    }

    fn place(&self, data: &mut MjData<&MjModel>, grasp: &Pose) {
        data.reset();
        let (hp, hq) = to_pos_quat_wxyz(&self.rest);
        let (op, oq) = to_pos_quat_wxyz(&(self.rest * grasp.inverse()));
        let qpos = data.qpos_mut();
        qpos[self.hand_qpos..self.hand_qpos + 3].copy_from_slice(&hp);
        qpos[self.hand_qpos + 3..self.hand_qpos + 7].copy_from_slice(&hq);
        for &a in &self.finger_qpos {
            qpos[a] = FINGER_MAX_OPENING_M;
        }
        qpos[self.object_qpos..self.object_qpos + 3].copy_from_slice(&op);
        qpos[self.object_qpos + 3..self.object_qpos + 7].copy_from_slice(&oq);
        self.set_target(data, &self.rest);
        data.ctrl_mut()[self.finger_actuator] = FINGER_MAX_OPENING_M;
        data.forward();
    }

    fn set_target(&self, data: &mut MjData<&MjModel>, target: &Pose) {
        let (p, q) = to_pos_quat_wxyz(target);
        data.mocap_pos_mut()[0] = p;
        data.mocap_quat_mut()[0] = q;
    }

    /// The jaw gap (m).
    fn gap(&self, data: &MjData<&MjModel>) -> f64 {
        let qpos = data.qpos();
        qpos[self.finger_qpos[0]] + qpos[self.finger_qpos[1]]
    }

    /// Whether the object touches each finger.
    fn touching(&self, data: &MjData<&MjModel>) -> [bool; 2] {
        let body_of = data.model().geom_bodyid();
        let mut touches = [false; 2];
        for c in data.contact().iter().filter(|c| c.exclude == 0) {
            let (b1, b2) = (body_of[c.geom1 as usize] as usize, body_of[c.geom2 as usize] as usize);
            for (k, &finger) in self.finger_bodies.iter().enumerate() {
                if (b1 == finger && b2 == self.object_body) || (b2 == finger && b1 == self.object_body) {
                    touches[k] = true;
                }
            }
        }
        touches
    }

    fn run_inner(
        &self,
        data: &mut MjData<&MjModel>,
        grasp: &Pose,
        mut trace: Option<&mut Vec<TraceStep>>,
    ) -> Result<TrialOutcome> {
        let t = grasp.translation.vector;
        if !(t.iter().all(|v| v.is_finite()) && grasp.rotation.coords.iter().all(|v| v.is_finite())) {
            return Err(Error::invalid("grasp pose", format!("{grasp:?} is not finite")));
        }
        self.place(data, grasp);
        let dt = self.scene.timestep();
        let p = &self.params;
        let mut hand = HandSetpoint::new(p, dt);
        let mut command = [0.0f64; 2];
        let mut steps = 0usize;
        for stage in Stage::ALL {
            if stage == Stage::Close {
                data.ctrl_mut()[self.finger_actuator] = 0.0;
            }
            let motions = self.stage_motions(stage);
            let stage_steps: usize =
                motions.iter().map(|m| (m.duration_s() / dt).round().max(1.0) as usize).sum();
            let mut step_in_stage = 0usize;
            let mut touched = [false; 2];
            for motion in motions {
                let n = (motion.duration_s() / dt).round().max(1.0) as usize;
                // Each leg starts from where the hand is: the original commanded every joint
                // from its measured state at the start of a shake, so an axis a leg does not
                // move holds still rather than chasing an earlier leg's end.
                if p.profile == CommandProfile::Ramp {
                    command = hand.setpoint;
                }
                let base = hand.setpoint;
                for i in 1..=n {
                    if let Some((axis, value)) = motion.command(p.profile, i as f64 / n as f64, base) {
                        command[axis] = value;
                    }
                    hand.follow(&command);
                    let target = self.rest * offset_pose(hand.setpoint);
                    self.set_target(data, &target);
                    data.step();
                    steps += 1;
                    step_in_stage += 1;
                    if p.early_exit && !self.fingers_open(data) {
                        return Ok(TrialOutcome {
                            success: false,
                            failed_stage: Some(stage),
                            final_gap_m: self.gap(data),
                            steps,
                        });
                    }
                    if p.require_touch && step_in_stage + HOLD_WINDOW_STEPS > stage_steps {
                        let t = self.touching(data);
                        touched = [touched[0] || t[0], touched[1] || t[1]];
                    }
                    if let Some(trace) = trace.as_deref_mut() {
                        trace.push(self.trace_step(data, stage, target));
                    }
                }
            }
            if !data.qpos().iter().all(|v| v.is_finite()) {
                return Err(Error::numerical(
                    format!("shaking trial of grasp {grasp:?}"),
                    format!("the simulation became non-finite during stage {}", stage.name()),
                ));
            }
            let holds = self.fingers_open(data) && (!p.require_touch || (touched[0] && touched[1]));
            if !holds {
                return Ok(TrialOutcome {
                    success: false,
                    failed_stage: Some(stage),
                    final_gap_m: self.gap(data),
                    steps,
                });
            }
        }
        let gap = self.gap(data);
        Ok(TrialOutcome { success: true, failed_stage: None, final_gap_m: gap, steps })
    }

    /// The trace's record of the step just taken.
    fn trace_step(&self, data: &MjData<&MjModel>, stage: Stage, target: Pose) -> TraceStep {
        let qpos = data.qpos();
        TraceStep {
            time_s: data.time(),
            stage,
            target,
            hand: body_pose(data, self.hand_body),
            object: body_pose(data, self.object_body),
            gap_m: qpos[self.finger_qpos[0]] + qpos[self.finger_qpos[1]],
        }
    }

    /// The success rule on the fingers: the jaw gap and each finger's opening above their
    /// minima.
    fn fingers_open(&self, data: &MjData<&MjModel>) -> bool {
        let qpos = data.qpos();
        let f = self.finger_qpos.map(|a| qpos[a]);
        self.gap(data) > self.params.min_gap_m && f.iter().all(|&v| v > self.params.min_finger_m)
    }

    /// The normal force (N) each finger presses on the object with, summed over its contacts.
    pub fn finger_forces_n(&self, data: &MjData<&MjModel>) -> [f64; 2] {
        let body_of = data.model().geom_bodyid();
        let mut f = [0.0; 2];
        for (i, c) in data.contact().iter().enumerate().filter(|(_, c)| c.exclude == 0) {
            let (b1, b2) = (body_of[c.geom1 as usize] as usize, body_of[c.geom2 as usize] as usize);
            for (k, &finger) in self.finger_bodies.iter().enumerate() {
                if (b1 == finger && b2 == self.object_body) || (b2 == finger && b1 == self.object_body) {
                    f[k] += data.contact_force(i)[0];
                }
            }
        }
        f
    }

    /// Places the object for `grasp` and closes the fingers for `close_s`, for inspecting the
    /// squeeze (forces, contacts); returns the state.
    pub fn close_only(&self, data: &mut MjData<&MjModel>, grasp: &Pose) -> Result<()> {
        self.place(data, grasp);
        data.ctrl_mut()[self.finger_actuator] = 0.0;
        let n = (self.params.close_s / self.scene.timestep()).round() as usize;
        for _ in 0..n {
            data.step();
        }
        Ok(())
    }
}
