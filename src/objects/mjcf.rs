//! An object as MJCF: its convex parts as inline mesh assets (no files needed) and a free body
//! of one mass, for the grasp and planning scenes.

use std::fmt::Write;

use super::mesh::TriMesh;
use crate::geometry::{Pose, pose::to_pos_quat_wxyz};
use crate::{Error, Result};

/// Physical properties of a simulated object.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObjectPhysics {
    /// Total mass (kg).
    pub mass_kg: f64,
    /// Sliding friction coefficient.
    pub friction: f64,
}

impl ObjectPhysics {
    /// A real object's physics from its material: the density (kg/m^3) times the mesh's
    /// volume (m^3) gives its mass; friction stays the protocol's 0.9.
    pub fn from_density(density_kg_m3: f64, volume_m3: f64) -> Result<Self> {
        let mass_kg = density_kg_m3 * volume_m3;
        if !(density_kg_m3 > 0.0 && density_kg_m3.is_finite() && mass_kg > 0.0 && mass_kg.is_finite()) {
            return Err(Error::invalid(
                "object density",
                format!("{density_kg_m3} kg/m^3 over {volume_m3} m^3 is not a positive mass"),
            ));
        }
        Error::within(
            "object density",
            density_kg_m3,
            DENSITY_KG_M3,
            "kg/m^3",
            "aerogel-light foam to the densest metals",
        )?;
        let physics = ObjectPhysics { mass_kg, ..ObjectPhysics::default() };
        physics.check().map_err(|e| {
            Error::invalid("object density", format!("{density_kg_m3} kg/m^3 over {volume_m3:.3e} m^3: {e}"))
        })?;
        Ok(physics)
    }

    /// Checks the values for sense: a mass a hand can be asked to grasp (1 g to 50 kg; MuJoCo
    /// refuses the inertia of a vanishing one) and a friction coefficient of real materials.
    pub fn check(&self) -> Result<()> {
        Error::within("object mass", self.mass_kg, MASS_KG, "kg", "a mass a hand can be asked to grasp")?;
        Error::within(
            "object friction",
            self.friction,
            FRICTION,
            "",
            "the friction coefficients of real materials",
        )
    }
}

/// The masses an object may have (kg).
pub const MASS_KG: (f64, f64) = (0.001, 50.0);
/// The densities an object's material may have (kg/m^3).
pub const DENSITY_KG_M3: (f64, f64) = (5.0, 25_000.0);
/// The friction coefficients an object may have.
pub const FRICTION: (f64, f64) = (0.01, 5.0);

impl Default for ObjectPhysics {
    /// 0.5 kg and friction 0.9, as the original shaking trials (docs/protocol.md).
    fn default() -> Self {
        ObjectPhysics { mass_kg: 0.5, friction: 0.9 }
    }
}

/// The mass distribution of a body: its centre of mass (body frame, m) and inertia tensor about
/// it (body axes, kg m^2) at the simulated mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Centre of mass (m).
    pub centre_m: [f64; 3],
    /// Inertia about the centre of mass (kg m^2).
    pub inertia_kg_m2: [[f64; 3]; 3],
}

/// MJCF for an object made of convex `parts` (object frame), named `name`, placed at `pose`:
/// returns (the `<asset>` element, the `<body>` element). The body has a free joint
/// `{name}_free`; its geoms collide with the robot (contype 2, conaffinity 1). With `mass`
/// (the mesh's own, which convex parts overfill: a mug's cavity, a bowl's hollow), the body
/// carries it as an explicit `<inertial>`; without, MuJoCo derives it from the parts at the
/// density that makes them weigh `physics.mass_kg`.
pub fn object_mjcf(
    name: &str,
    parts: &[TriMesh],
    physics: &ObjectPhysics,
    mass: Option<&MassProperties>,
    pose: &Pose,
) -> Result<(String, String)> {
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        return Err(Error::invalid(
            format!("object name {name:?}"),
            "must be non-empty ASCII letters, digits, _ or -",
        ));
    }
    if !(physics.mass_kg > 0.0 && physics.mass_kg.is_finite()) {
        return Err(Error::invalid("object mass", format!("{} kg is not positive", physics.mass_kg)));
    }
    if !(physics.friction >= 0.0 && physics.friction.is_finite()) {
        return Err(Error::invalid(
            "object friction",
            format!("{} is not a friction coefficient", physics.friction),
        ));
    }
    let volume: f64 = parts.iter().map(TriMesh::signed_volume).sum();
    if parts.is_empty() || volume.is_nan() || volume <= 0.0 {
        return Err(Error::invalid(format!("parts of object {name}"), "enclose no volume"));
    }
    let density = physics.mass_kg / volume;
    let mut asset = String::from("<asset>\n");
    let mut body = String::new();
    let (p, q) = to_pos_quat_wxyz(pose);
    writeln!(
        body,
        "<body name=\"{name}\" pos=\"{} {} {}\" quat=\"{} {} {} {}\">",
        p[0], p[1], p[2], q[0], q[1], q[2], q[3]
    )
    .unwrap();
    writeln!(body, "  <freejoint name=\"{name}_free\"/>").unwrap();
    if let Some(m) = mass {
        let [c, i] = [m.centre_m, [0, 1, 2].map(|k| m.inertia_kg_m2[k][k])];
        let off = m.inertia_kg_m2;
        if !(c.iter().chain(i.iter()).all(|v| v.is_finite()) && i.iter().all(|v| *v > 0.0)) {
            return Err(Error::invalid(
                format!("mass properties of object {name}"),
                format!("{m:?} are not physical"),
            ));
        }
        writeln!(
            body,
            "  <inertial pos=\"{} {} {}\" mass=\"{}\" fullinertia=\"{} {} {} {} {} {}\"/>",
            c[0], c[1], c[2], physics.mass_kg, i[0], i[1], i[2], off[0][1], off[0][2], off[1][2]
        )
        .unwrap();
    }
    for (i, part) in parts.iter().enumerate() {
        let verts: Vec<String> =
            part.vertices.iter().map(|v| format!("{:.7} {:.7} {:.7}", v.x, v.y, v.z)).collect();
        let faces: Vec<String> =
            part.triangles.iter().map(|t| format!("{} {} {}", t[0], t[1], t[2])).collect();
        writeln!(
            asset,
            "  <mesh name=\"{name}_part{i}\" vertex=\"{}\" face=\"{}\"/>",
            verts.join(" "),
            faces.join(" ")
        )
        .unwrap();
        writeln!(
            body,
            "  <geom name=\"{name}_part{i}\" type=\"mesh\" mesh=\"{name}_part{i}\" density=\"{density}\" \
             contype=\"2\" conaffinity=\"1\" condim=\"4\" friction=\"{} 0.005 0.0001\"/>",
            physics.friction
        )
        .unwrap();
    }
    asset.push_str("</asset>");
    body.push_str("</body>");
    Ok((asset, body))
}
