//! Executing a plan with the simulated Panda (docs/planner.md 6): the object floating at its pose,
//! gravity off (the paper's protocol), the arm's position servos commanded to each waypoint in
//! turn, then the fingers closed, the hand lifted 0.3 m in 10 steps and held.
//!
//! Success as the paper scores it: both fingers still open more than 1 mm at the end. Beside
//! it, stricter: both pads touch the object at the end and it rose with the hand.

use serde::{Deserialize, Serialize};

use super::arm::{PandaHandles, body_pose};
use super::scene::{ObjKind, Scene};
use crate::geometry::Pose;
use crate::kinematics::{IkOptions, SerialChain, solve_ik};
use crate::objects::asset::ObjectAsset;
use crate::robot::ArmConfig;
use crate::robot::Panda;
use crate::robot::panda::{BODIES, FINGER_MAX_OPENING_M};
use crate::sim::mjcf::add_sections;
use crate::{Error, Result};

/// Timing and amounts of an execution; the defaults are the original's, except where noted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExecutionOptions {
    /// Each waypoint is commanded for this long (s).
    pub waypoint_s: f64,
    /// The last waypoint is held this long before closing (s; the original closed at once, its
    /// arm still 27% of a step behind; the servos' lag here is about 0.1 s, as PyBullet's).
    pub settle_s: f64,
    /// Closing, then each hold and lift step, takes this long (s).
    pub step_s: f64,
    /// Hold steps after closing.
    pub hold_steps: usize,
    /// Total lift (m).
    pub lift_m: f64,
    /// Lift steps.
    pub lift_steps: usize,
    /// Hold steps after the lift.
    pub lift_hold_steps: usize,
    /// A finger closed to this or less failed (m).
    pub min_finger_m: f64,
    /// The strict success needs the object to rise at least this much (m).
    pub min_object_rise_m: f64,
    /// The simulation step (s): 1 ms, as the original's PyBullet ran. At MuJoCo's 2 ms the
    /// fingers chatter against a held object on the arm (not on the floating hand) and walk it
    /// out of the grasp.
    pub timestep_s: f64,
    /// Each command is reached by a linear ramp of the setpoint over its duration (the real
    /// robot's plans were interpolated at 1 kHz); without, the setpoint jumps (PyBullet's).
    pub ramp: bool,
}

impl Default for ExecutionOptions {
    fn default() -> Self {
        ExecutionOptions {
            waypoint_s: 0.13,
            settle_s: 0.5,
            step_s: 0.13,
            hold_steps: 3,
            lift_m: 0.3,
            lift_steps: 10,
            lift_hold_steps: 10,
            min_finger_m: 0.001,
            min_object_rise_m: 0.25,
            timestep_s: 0.001,
            ramp: true,
        }
    }
}

impl ExecutionOptions {
    /// Checks every setting; the error names it, its value and its range.
    pub fn check(&self) -> Result<()> {
        for (name, v) in [
            ("waypoint_s", self.waypoint_s),
            ("step_s", self.step_s),
            ("timestep_s", self.timestep_s),
            ("min_finger_m", self.min_finger_m),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(Error::invalid(
                    format!("execution setting {name}"),
                    format!("{v} is not a positive finite number"),
                ));
            }
        }
        for (name, v) in [
            ("settle_s", self.settle_s),
            ("lift_m", self.lift_m),
            ("min_object_rise_m", self.min_object_rise_m),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(Error::invalid(
                    format!("execution setting {name}"),
                    format!("{v} is not a finite number >= 0"),
                ));
            }
        }
        if self.lift_steps == 0 {
            return Err(Error::invalid("execution setting lift_steps", "0 is not at least 1"));
        }
        if self.timestep_s > self.waypoint_s.min(self.step_s) {
            return Err(Error::invalid(
                "execution setting timestep_s",
                format!(
                    "{} s is longer than a waypoint ({} s) or a step ({} s)",
                    self.timestep_s, self.waypoint_s, self.step_s
                ),
            ));
        }
        Ok(())
    }
}

/// What happened when a plan ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Execution {
    /// The paper's success: both fingers open more than `min_finger_m` at the end.
    pub success: bool,
    /// Both pads touch the object at the end and it rose at least `min_object_rise_m`.
    pub held: bool,
    /// The fingers' openings at the end (m).
    pub final_fingers_m: [f64; 2],
    /// How far the object rose (m).
    pub object_rise_m: f64,
    /// How far the object was pushed before the fingers closed (m).
    pub pushed_before_close_m: f64,
    /// Whether any part of the arm touched the object during the reach.
    pub contact_during_reach: bool,
    /// The hand's distance from the planned last waypoint's hand pose when closing (m).
    pub tracking_error_m: f64,
    /// The first lift step whose pose could not keep the hand's orientation (from it on the
    /// lift solves for the position only, as the original's lift always did).
    pub lift_orientation_dropped_at: Option<usize>,
    /// A lift step not even the position of which could be reached (the lift then held).
    pub lift_ik_failed: Option<usize>,
}

/// The Panda and one floating object, gravity off: the planning scene of the paper.
pub struct ExecutionScene {
    scene: Scene,
    panda: PandaHandles,
    object_body: usize,
    robot_bodies: Vec<usize>,
    finger_bodies: [usize; 2],
    chain: SerialChain,
}

impl ExecutionScene {
    /// The arm (mjcf/panda.xml) with `asset` floating at `object_pose`, gravity off, the hand's
    /// contact model that of the labelling trial, stepped at `opts.timestep_s`.
    pub fn new(asset: &ObjectAsset, object_pose: &Pose, opts: &ExecutionOptions) -> Result<Self> {
        Self::build(asset, object_pose, None, opts)
    }

    /// The real-system protocol's scene: the arm, `table`, and `asset` resting on it at
    /// `object_pose` (a settled pose), gravity on (the arm's bodies are gravity-compensated, as
    /// the Panda's controller does).
    pub fn on_table(
        asset: &ObjectAsset,
        object_pose: &Pose,
        table: &crate::sim::table::TableSpec,
        opts: &ExecutionOptions,
    ) -> Result<Self> {
        table.check()?;
        Self::build(asset, object_pose, Some(table), opts)
    }

    fn build(
        asset: &ObjectAsset,
        object_pose: &Pose,
        table: Option<&crate::sim::table::TableSpec>,
        opts: &ExecutionOptions,
    ) -> Result<Self> {
        opts.check()?;
        let (asset_xml, body_xml) = asset.to_mjcf(object_pose)?;
        let world = match table {
            Some(t) => format!("{}\n{body_xml}", t.mjcf_geom()),
            None => body_xml,
        };
        let xml = add_sections(&crate::sim::mjcf::panda_scene_xml_with(&world)?, &asset_xml)?;
        let name = &asset.manifest.name;
        let mut scene = Scene::from_xml_str(&xml, &format!("planning scene of object {name}"))?;
        if table.is_none() {
            scene.set_gravity([0.0; 3])?;
        }
        // The hand's contact model of the trial that labelled the grasps.
        super::hand::HandPhysics::default().apply(&mut scene)?;
        scene.set_timestep(opts.timestep_s)?;

        let panda = PandaHandles::find(&scene)?;
        let object_body = scene.id(ObjKind::Body, name)?;
        let robot_bodies = BODIES.iter().map(|b| scene.id(ObjKind::Body, b)).collect::<Result<_>>()?;
        let finger_bodies =
            [scene.id(ObjKind::Body, "left_finger")?, scene.id(ObjKind::Body, "right_finger")?];
        Ok(ExecutionScene {
            scene,
            panda,
            object_body,
            robot_bodies,
            finger_bodies,
            chain: Panda::hand_chain()?,
        })
    }

    /// The MuJoCo scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Runs `waypoints` from `start` and scores the grasp.
    pub fn execute(
        &self,
        start: &ArmConfig,
        waypoints: &[ArmConfig],
        opts: &ExecutionOptions,
    ) -> Result<Execution> {
        opts.check()?;
        let last = self.check_plan(start, waypoints)?;
        let dt = self.scene.timestep();
        let steps = |s: f64| (s / dt).round().max(1.0) as usize;
        let mut data = self.scene.make_data();
        self.panda.set_state(&mut data, start, FINGER_MAX_OPENING_M)?;
        let object_start = body_pose(&data, self.object_body);
        let mut contact_during_reach = false;
        // The arm's setpoint moves from where it was to each new command over the command's
        // duration (linearly, with `ramp`), or jumps there.
        let mut setpoint = *start;
        let mut run = |data: &mut mujoco_rs::prelude::MjData<&mujoco_rs::prelude::MjModel>,
                       q: &ArmConfig,
                       opening: f64,
                       n: usize,
                       watch: bool|
         -> Result<bool> {
            let from = setpoint;
            let mut touched = false;
            for s in 1..=n {
                let t = if opts.ramp { s as f64 / n as f64 } else { 1.0 };
                let c: ArmConfig = std::array::from_fn(|j| from[j] + (q[j] - from[j]) * t);
                self.panda.command(data, &c, opening)?;
                data.step();
                if watch {
                    touched |= self.robot_touches_object(data);
                }
            }
            setpoint = *q;
            if !data.qpos().iter().all(|v| v.is_finite()) {
                return Err(Error::numerical("execution", "the simulation state became non-finite"));
            }
            Ok(touched)
        };
        for q in waypoints {
            contact_during_reach |= run(&mut data, q, FINGER_MAX_OPENING_M, steps(opts.waypoint_s), true)?;
        }
        contact_during_reach |= run(&mut data, last, FINGER_MAX_OPENING_M, steps(opts.settle_s), true)?;
        let planned_hand = self.chain.tip_pose(last)?;
        let actual = self.panda.arm_q(&data);
        let actual_hand = self.chain.tip_pose(&actual).unwrap_or(planned_hand);
        let tracking_error_m = (planned_hand.translation.vector - actual_hand.translation.vector).norm();
        let pushed_before_close_m =
            (body_pose(&data, self.object_body).translation.vector - object_start.translation.vector).norm();
        // Close, hold, lift with the hand's orientation kept, hold.
        let mut command = *last;
        run(&mut data, &command, 0.0, steps(opts.step_s) * (1 + opts.hold_steps), false)?;
        let lift_from = self.chain.tip_pose(&command)?;
        let (mut lift_ik_failed, mut lift_orientation_dropped_at) = (None, None);
        let mut ik = IkOptions { random_restarts: 0, ..IkOptions::default() };
        for k in 1..=opts.lift_steps {
            let target =
                Pose::translation(0.0, 0.0, opts.lift_m * k as f64 / opts.lift_steps as f64) * lift_from;
            let mut solved = solve_ik(&self.chain, &target, &[command.to_vec()], &ik);
            if ik.match_orientation && matches!(solved, Err(Error::IkUnreachable { .. })) {
                lift_orientation_dropped_at = Some(k);
                ik.match_orientation = false;
                solved = solve_ik(&self.chain, &target, &[command.to_vec()], &ik);
            }
            match solved {
                Ok(sol) => command = std::array::from_fn(|j| sol.q[j]),
                Err(Error::IkUnreachable { .. }) => {
                    lift_ik_failed = Some(k);
                    break;
                }
                Err(e) => return Err(e),
            }
            run(&mut data, &command, 0.0, steps(opts.step_s), false)?;
        }
        run(&mut data, &command, 0.0, steps(opts.step_s) * opts.lift_hold_steps, false)?;
        let fingers = self.panda.finger_openings(&data);
        let success = fingers.iter().all(|&f| f > opts.min_finger_m);
        let object_rise_m = body_pose(&data, self.object_body).translation.z - object_start.translation.z;
        let touching = self.fingers_touch_object(&data);
        Ok(Execution {
            success,
            held: success && touching.iter().all(|&t| t) && object_rise_m >= opts.min_object_rise_m,
            final_fingers_m: fingers,
            object_rise_m,
            pushed_before_close_m,
            contact_during_reach,
            tracking_error_m,
            lift_orientation_dropped_at,
            lift_ik_failed,
        })
    }

    /// The plan's last waypoint, or an error naming what is wrong with the start or a waypoint.
    fn check_plan<'w>(&self, start: &ArmConfig, waypoints: &'w [ArmConfig]) -> Result<&'w ArmConfig> {
        let Some(last) = waypoints.last() else {
            return Err(Error::invalid("plan to execute", "has no waypoints"));
        };
        self.chain.check_config(start).map_err(|e| Error::invalid("execution start", e.to_string()))?;
        for (i, q) in waypoints.iter().enumerate() {
            if !q.iter().all(|v| v.is_finite()) {
                return Err(Error::invalid(
                    "plan to execute",
                    format!("waypoint {} is not finite: {q:?}", i + 1),
                ));
            }
        }
        Ok(last)
    }

    fn contacts_with_object<'d>(
        &'d self,
        data: &'d mujoco_rs::prelude::MjData<&mujoco_rs::prelude::MjModel>,
    ) -> impl Iterator<Item = usize> + 'd {
        let body_of = data.model().geom_bodyid();
        data.contact().iter().filter(|c| c.exclude == 0).filter_map(move |c| {
            let (b1, b2) = (body_of[c.geom1 as usize] as usize, body_of[c.geom2 as usize] as usize);
            if b1 == self.object_body {
                Some(b2)
            } else if b2 == self.object_body {
                Some(b1)
            } else {
                None
            }
        })
    }

    fn robot_touches_object(&self, data: &mujoco_rs::prelude::MjData<&mujoco_rs::prelude::MjModel>) -> bool {
        self.contacts_with_object(data).any(|b| self.robot_bodies.contains(&b))
    }

    fn fingers_touch_object(
        &self,
        data: &mujoco_rs::prelude::MjData<&mujoco_rs::prelude::MjModel>,
    ) -> [bool; 2] {
        let mut t = [false; 2];
        for b in self.contacts_with_object(data) {
            for (k, f) in self.finger_bodies.iter().enumerate() {
                t[k] |= b == *f;
            }
        }
        t
    }
}
