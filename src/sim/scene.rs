//! A MuJoCo scene: an immutable model loaded from MJCF, with the name lookups the toolkit needs.
//!
//! Like MuJoCo's own API, the model (`Scene`) never changes while a simulation runs; each
//! simulation owns its state (`MjData`), made by [`Scene::make_data`].

use std::path::Path;

use mujoco_rs::prelude::{MjData, MjModel, MjModelError, MjtObjBase};

use super::runtime;
use crate::{Error, Result};

/// A loaded MuJoCo model and where it came from (for error messages).
pub struct Scene {
    model: MjModel,
    origin: String,
}

impl std::fmt::Debug for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scene").field("origin", &self.origin).finish_non_exhaustive()
    }
}

fn mjcf_error(origin: &str, e: MjModelError) -> Error {
    let message = match e {
        MjModelError::LoadFailed(m) => m,
        other => other.to_string(),
    };
    let message = message.trim().to_string();
    let message = if message.is_empty() { "MuJoCo gave no reason".to_string() } else { message };
    Error::Mjcf { origin: origin.to_string(), message }
}

impl Scene {
    /// Loads a scene from an MJCF string. `origin` names it in error messages
    /// (for example "built-in falling-box scene").
    ///
    /// Mesh and texture files referenced by the string cannot be found (there is no folder to
    /// resolve them against): use [`Scene::from_file`] for such scenes.
    pub fn from_xml_str(xml: &str, origin: &str) -> Result<Self> {
        runtime::ensure()?;
        if xml.trim().is_empty() {
            return Err(Error::Mjcf { origin: origin.to_string(), message: "the MJCF text is empty".into() });
        }
        let model = MjModel::from_xml_string(xml).map_err(|e| mjcf_error(origin, e))?;
        Scene::checked(model, origin)
    }

    /// A compiled model whose options a simulation can run with: MuJoCo compiles a zero or
    /// negative timestep without a word, and steps time backwards with it.
    fn checked(model: MjModel, origin: &str) -> Result<Self> {
        let dt = model.ffi().opt.timestep;
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(Error::Mjcf {
                origin: origin.to_string(),
                message: format!("option timestep=\"{dt}\" is not a positive number of seconds"),
            });
        }
        Ok(Scene { model, origin: origin.to_string() })
    }

    /// Loads a scene from an MJCF file; assets are resolved relative to the file's folder.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        runtime::ensure()?;
        let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
        if !meta.is_file() {
            return Err(Error::invalid(format!("MJCF path {}", path.display()), "is not a file"));
        }
        let Some(text_path) = path.to_str() else {
            return Err(Error::invalid(format!("MJCF path {}", path.display()), "is not valid UTF-8"));
        };
        if text_path.contains('\0') {
            return Err(Error::invalid(format!("MJCF path {text_path:?}"), "contains a NUL byte"));
        }
        let origin = path.display().to_string();
        let model = MjModel::from_xml(path).map_err(|e| mjcf_error(&origin, e))?;
        Scene::checked(model, &origin)
    }

    /// The MuJoCo model.
    pub fn model(&self) -> &MjModel {
        &self.model
    }

    /// Where the scene was loaded from.
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// A fresh simulation state at the model's reference configuration, forward kinematics done.
    pub fn make_data(&self) -> MjData<&MjModel> {
        let mut data = self.model.make_data();
        data.forward();
        data
    }

    /// Sets gravity (m/s^2, world frame), e.g. `[0.0; 3]` for the shaking trials. Needs the
    /// scene unborrowed: no `MjData` of it may be alive.
    pub fn set_gravity(&mut self, gravity: [f64; 3]) -> Result<()> {
        if !gravity.iter().all(|g| g.is_finite()) {
            return Err(Error::invalid("gravity", format!("{gravity:?} is not finite")));
        }
        // SAFETY: a plain numeric field of mjOption; `&mut self` proves no MjData borrows the
        // model while it changes.
        unsafe { self.model.ffi_mut().opt.gravity = gravity };
        Ok(())
    }

    /// Sets the simulation timestep (s). Needs the scene unborrowed, as [`Scene::set_gravity`].
    pub fn set_timestep(&mut self, timestep_s: f64) -> Result<()> {
        if !(timestep_s > 0.0 && timestep_s.is_finite()) {
            return Err(Error::invalid("timestep", format!("{timestep_s} s is not positive")));
        }
        // SAFETY: a plain numeric field of mjOption; `&mut self` proves no MjData borrows it.
        unsafe { self.model.ffi_mut().opt.timestep = timestep_s };
        Ok(())
    }

    /// Turns MuJoCo's multi-point convex collision (`multiccd`, on by default) on or off: off,
    /// a pair of convex geoms touches at one point.
    pub fn set_multiccd(&mut self, on: bool) {
        let bit = mujoco_rs::mujoco_c::mjtDisableBit::mjDSBL_MULTICCD as i32;
        // SAFETY: a plain bit field of mjOption; `&mut self` proves no MjData borrows it.
        unsafe {
            let opt = &mut self.model.ffi_mut().opt;
            if on {
                opt.disableflags &= !bit;
            } else {
                opt.disableflags |= bit;
            }
        }
    }

    /// Sets the passes of MuJoCo's no-slip solver after each step (0: none).
    pub fn set_noslip_iterations(&mut self, iterations: u32) {
        // SAFETY: a plain numeric field of mjOption; `&mut self` proves no MjData borrows it.
        unsafe { self.model.ffi_mut().opt.noslip_iterations = iterations.min(i32::MAX as u32) as i32 };
    }

    /// Sets geom `geom`'s friction (sliding, torsional (m), rolling (m)).
    pub fn set_geom_friction(&mut self, geom: usize, friction: [f64; 3]) -> Result<()> {
        let ngeom = self.model.ffi().ngeom as usize;
        if geom >= ngeom {
            return Err(Error::invalid(format!("geom {geom}"), format!("the scene has {ngeom} geoms")));
        }
        if !friction.iter().all(|f| *f >= 0.0 && f.is_finite()) {
            return Err(Error::invalid(
                format!("friction of geom {geom}"),
                format!("{friction:?} is not non-negative"),
            ));
        }
        // SAFETY: geom_friction holds 3 * ngeom numbers and `geom < ngeom`; `&mut self` proves
        // no MjData borrows the model while it changes.
        unsafe {
            let row = self.model.ffi_mut().geom_friction.add(3 * geom);
            for (k, f) in friction.iter().enumerate() {
                *row.add(k) = *f;
            }
        }
        Ok(())
    }

    /// Sets actuator `actuator`'s force range (N or N m): `[lower, upper]`.
    pub fn set_actuator_forcerange(&mut self, actuator: usize, range: [f64; 2]) -> Result<()> {
        let nu = self.model.ffi().nu as usize;
        if actuator >= nu {
            return Err(Error::invalid(
                format!("actuator {actuator}"),
                format!("the scene has {nu} actuators"),
            ));
        }
        if !(range[0] <= range[1] && range.iter().all(|f| f.is_finite())) {
            return Err(Error::invalid(
                format!("force range of actuator {actuator}"),
                format!("{range:?} is not a range"),
            ));
        }
        // SAFETY: actuator_forcerange holds 2 * nu numbers and `actuator < nu`; `&mut self`
        // proves no MjData borrows the model while it changes.
        unsafe {
            let row = self.model.ffi_mut().actuator_forcerange.add(2 * actuator);
            *row = range[0];
            *row.add(1) = range[1];
        }
        Ok(())
    }

    /// Gravity of the scene (m/s^2, world frame).
    pub fn gravity(&self) -> [f64; 3] {
        self.model.ffi().opt.gravity
    }

    /// The simulation timestep in seconds.
    pub fn timestep(&self) -> f64 {
        self.model.ffi().opt.timestep
    }

    /// The id of the object of `kind` called `name`, or an error naming both.
    pub fn id(&self, kind: ObjKind, name: &str) -> Result<usize> {
        if name.contains('\0') {
            return Err(Error::invalid(format!("{} name {name:?}", kind.label()), "contains a NUL byte"));
        }
        self.model.name_to_id(kind.mjt(), name).ok_or_else(|| Error::NotFound {
            kind: kind.label(),
            name: name.to_string(),
            origin: self.origin.clone(),
        })
    }
}

/// The kinds of named MuJoCo objects the toolkit looks up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjKind {
    /// A body.
    Body,
    /// A joint.
    Joint,
    /// A geom.
    Geom,
    /// A site.
    Site,
    /// An actuator.
    Actuator,
}

impl ObjKind {
    fn mjt(self) -> MjtObjBase {
        match self {
            ObjKind::Body => MjtObjBase::mjOBJ_BODY,
            ObjKind::Joint => MjtObjBase::mjOBJ_JOINT,
            ObjKind::Geom => MjtObjBase::mjOBJ_GEOM,
            ObjKind::Site => MjtObjBase::mjOBJ_SITE,
            ObjKind::Actuator => MjtObjBase::mjOBJ_ACTUATOR,
        }
    }

    fn label(self) -> &'static str {
        match self {
            ObjKind::Body => "body",
            ObjKind::Joint => "joint",
            ObjKind::Geom => "geom",
            ObjKind::Site => "site",
            ObjKind::Actuator => "actuator",
        }
    }
}

/// What [`step_summary`] saw.
#[derive(Debug, Clone, Copy)]
pub struct StepSummary {
    /// Steps taken.
    pub steps: usize,
    /// Simulated time, in seconds.
    pub sim_time_s: f64,
    /// Bodies in the model, the world included.
    pub bodies: usize,
    /// Contacts active after the last step.
    pub contacts: usize,
    /// Wall-clock steps per second on this thread.
    pub steps_per_s: f64,
}

impl std::fmt::Display for StepSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} bodies, {} steps ({:.3} s simulated) at {:.0} steps/s, {} contacts at the end",
            self.bodies, self.steps, self.sim_time_s, self.steps_per_s, self.contacts
        )
    }
}

/// The most time steps one call steps a scene by.
pub const MAX_STEPS: u64 = 10_000_000;
/// Why [`MAX_STEPS`] is where it is.
pub const MAX_STEPS_SENSE: &str = "about 100 s of MuJoCo at 1e5 steps/s; a shaking trial takes 2000";

/// Steps a fresh state of `scene` `steps` times from its reference configuration and
/// reports what happened; an error if the state turns non-finite.
pub fn step_summary(scene: &Scene, steps: usize) -> Result<StepSummary> {
    Error::count_within("steps", steps as u64, (0, MAX_STEPS), MAX_STEPS_SENSE)?;
    let mut data = scene.make_data();
    let start = std::time::Instant::now();
    for i in 0..steps {
        data.step();
        if i % 100 == 99 && !data.qpos().iter().all(|v| v.is_finite()) {
            return Err(Error::numerical(
                format!("simulation of {}", scene.origin()),
                format!("the state became non-finite by step {}", i + 1),
            ));
        }
    }
    let elapsed = start.elapsed().as_secs_f64();
    // MuJoCo resets a state it cannot integrate (a huge or non-finite position, velocity or
    // acceleration) with only a warning, and goes on from the reset: the run is not the model's.
    use mujoco_rs::prelude::MjtWarning;
    for (warning, what) in [
        (MjtWarning::mjWARN_BADQPOS, "position"),
        (MjtWarning::mjWARN_BADQVEL, "velocity"),
        (MjtWarning::mjWARN_BADQACC, "acceleration"),
    ] {
        let n = data.warning()[warning as usize].number;
        if n > 0 {
            return Err(Error::numerical(
                format!("simulation of {}", scene.origin()),
                format!(
                    "MuJoCo reset the state {n} time(s) over a huge or non-finite {what} (dof {}): the result is not the model's",
                    data.warning()[warning as usize].lastinfo
                ),
            ));
        }
    }
    Ok(StepSummary {
        steps,
        sim_time_s: data.time(),
        bodies: scene.model().ffi().nbody as usize,
        contacts: data.ncon() as usize,
        steps_per_s: steps as f64 / elapsed.max(1e-12),
    })
}
