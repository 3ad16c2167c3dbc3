//! The robot in a recording: each link's collision primitives at its FK pose.

use std::collections::BTreeMap;

use crate::geometry::{Pose, pose::from_xyz_rpy};
use crate::kinematics::SerialChain;
use crate::robot::panda::{FINGER_MAX_OPENING_M, PANDA_URDF};
use crate::{Error, Result};

use super::{log_err, quaternion, transform};

/// A collision primitive in its link's frame.
#[derive(Debug, Clone)]
pub enum Shape {
    /// A box of these half extents (m).
    Box { half: [f64; 3] },
    /// A sphere of this radius (m).
    Sphere { radius: f64 },
    /// A cylinder along local z, centred.
    Cylinder { radius: f64, length: f64 },
}

/// The Panda's links as drawable shapes, with the chains that place them.
#[derive(Debug, Clone)]
pub struct RobotDrawing {
    arm: SerialChain,
    fingers: [SerialChain; 2],
    shapes: BTreeMap<String, Vec<(Pose, Shape)>>,
}

impl RobotDrawing {
    /// The Panda from its shipped URDF.
    pub fn panda() -> Result<Self> {
        let origin = "urdf/panda.urdf";
        let robot = urdf_rs::read_from_string(PANDA_URDF)
            .map_err(|e| Error::invalid(format!("URDF {origin}"), e.to_string()))?;
        let mut shapes = BTreeMap::new();
        for link in &robot.links {
            let v: Vec<(Pose, Shape)> = link
                .collision
                .iter()
                .filter_map(|c| {
                    let shape = match &c.geometry {
                        urdf_rs::Geometry::Box { size } => {
                            Shape::Box { half: [size.0[0] / 2.0, size.0[1] / 2.0, size.0[2] / 2.0] }
                        }
                        urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
                        urdf_rs::Geometry::Cylinder { radius, length } => {
                            Shape::Cylinder { radius: *radius, length: *length }
                        }
                        _ => return None,
                    };
                    Some((from_xyz_rpy(c.origin.xyz.0, c.origin.rpy.0), shape))
                })
                .collect();
            shapes.insert(link.name.clone(), v);
        }
        Ok(RobotDrawing {
            arm: SerialChain::from_urdf_robot(&robot, "link0", "hand", origin)?,
            fingers: [
                SerialChain::from_urdf_robot(&robot, "link0", "left_finger", origin)?,
                SerialChain::from_urdf_robot(&robot, "link0", "right_finger", origin)?,
            ],
            shapes,
        })
    }

    /// World pose of every link that has shapes, for arm configuration `q` and finger opening
    /// `opening_m` (each finger, 0..0.04).
    pub fn link_poses(&self, q: &[f64], opening_m: f64) -> Result<Vec<(String, Pose)>> {
        if !(0.0..=FINGER_MAX_OPENING_M).contains(&opening_m) {
            return Err(Error::invalid("finger opening", format!("{opening_m} m is outside 0..0.04 m")));
        }
        let mut out: Vec<(String, Pose)> =
            self.arm.frame_names().map(String::from).zip(self.arm.fk(q)?).collect();
        let mut qf = q.to_vec();
        qf.push(opening_m);
        for chain in &self.fingers {
            let frames = chain.fk(&qf)?;
            let name = chain.frame_names().last().expect("tip").to_string();
            out.push((name, *frames.last().expect("tip")));
        }
        out.retain(|(n, _)| self.shapes.get(n).is_some_and(|s| !s.is_empty()));
        Ok(out)
    }

    /// Logs the robot under `prefix` (one entity per link, its shapes beneath it).
    pub fn log(&self, rec: &rerun::RecordingStream, prefix: &str, q: &[f64], opening_m: f64) -> Result<()> {
        let colour = rerun::Color::from_rgb(200, 200, 210);
        for (link, pose) in self.link_poses(q, opening_m)? {
            let path = format!("{prefix}/{link}");
            rec.log(path.as_str(), &transform(&pose)).map_err(|e| log_err(&path, e))?;
            let shapes = &self.shapes[&link];
            let centre = |p: &Pose| {
                let t = p.translation.vector;
                [t.x as f32, t.y as f32, t.z as f32]
            };
            let (mut boxes, mut spheres, mut cylinders) = (Vec::new(), Vec::new(), Vec::new());
            for (p, s) in shapes {
                match s {
                    Shape::Box { half } => boxes.push((p, *half)),
                    Shape::Sphere { radius } => spheres.push((p, *radius)),
                    Shape::Cylinder { radius, length } => cylinders.push((p, *radius, *length)),
                }
            }
            if !boxes.is_empty() {
                let a = rerun::Boxes3D::from_centers_and_half_sizes(
                    boxes.iter().map(|(p, _)| centre(p)),
                    boxes.iter().map(|(_, h)| [h[0] as f32, h[1] as f32, h[2] as f32]),
                )
                .with_quaternions(boxes.iter().map(|(p, _)| quaternion(p)))
                .with_colors([colour])
                .with_fill_mode(rerun::FillMode::Solid);
                rec.log(format!("{path}/boxes"), &a).map_err(|e| log_err(&path, e))?;
            }
            if !spheres.is_empty() {
                let a = rerun::Ellipsoids3D::from_centers_and_radii(
                    spheres.iter().map(|(p, _)| centre(p)),
                    spheres.iter().map(|(_, r)| *r as f32),
                )
                .with_colors([colour])
                .with_fill_mode(rerun::FillMode::Solid);
                rec.log(format!("{path}/spheres"), &a).map_err(|e| log_err(&path, e))?;
            }
            if !cylinders.is_empty() {
                let a = rerun::Cylinders3D::from_lengths_and_radii(
                    cylinders.iter().map(|(_, _, l)| *l as f32),
                    cylinders.iter().map(|(_, r, _)| *r as f32),
                )
                .with_centers(cylinders.iter().map(|(p, _, _)| centre(p)))
                .with_quaternions(cylinders.iter().map(|(p, _, _)| quaternion(p)))
                .with_colors([colour])
                .with_fill_mode(rerun::FillMode::Solid);
                rec.log(format!("{path}/cylinders"), &a).map_err(|e| log_err(&path, e))?;
            }
        }
        Ok(())
    }
}
