//! The robot in a recording: its links nested as the kinematic tree (`robot/link0/link1/...`),
//! each link's collision primitives static in its own frame, and its joint transforms static
//! (one configuration) or on a timeline (a planned trajectory animates it).

use std::collections::BTreeMap;

use crate::geometry::{Pose, pose::from_xyz_rpy};
use crate::kinematics::SerialChain;
use crate::robot::panda::{FINGER_MAX_OPENING_M, PANDA_URDF};
use crate::{Error, Result};

use super::{log_err, palette, paths, quaternion, transform};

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
        let robot =
            urdf_rs::read_from_string(PANDA_URDF).map_err(Error::external(format!("URDF {origin}")))?;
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

    /// Every link's entity path below the robot's root, nested as the kinematic tree
    /// (`link0/link1/.../hand/left_finger`), with its pose in the base frame, for arm
    /// configuration `q` and finger opening `opening_m` (each finger, 0..0.04).
    pub fn link_tree(&self, q: &[f64], opening_m: f64) -> Result<Vec<(String, Pose)>> {
        if !(0.0..=FINGER_MAX_OPENING_M).contains(&opening_m) {
            return Err(Error::invalid("finger opening", format!("{opening_m} m is outside 0..0.04 m")));
        }
        let mut out = Vec::new();
        let mut path = String::new();
        for (name, pose) in self.arm.frame_names().zip(self.arm.fk(q)?) {
            path = if path.is_empty() { name.to_string() } else { format!("{path}/{name}") };
            out.push((path.clone(), pose));
        }
        let hand = path;
        let mut qf = q.to_vec();
        qf.push(opening_m);
        for chain in &self.fingers {
            let frames = chain.fk(&qf)?;
            let name = chain.frame_names().last().expect("tip").to_string();
            out.push((format!("{hand}/{name}"), *frames.last().expect("tip")));
        }
        Ok(out)
    }

    /// The link's name: the last element of its tree path.
    fn link_name(path: &str) -> &str {
        path.rsplit('/').next().unwrap_or(path)
    }

    /// Logs each link's transform relative to its parent link under `root/robot`, on the
    /// current time (a configuration of a trajectory), or static when `static_`.
    pub fn log_configuration(
        &self,
        rec: &rerun::RecordingStream,
        root: &str,
        q: &[f64],
        opening_m: f64,
        static_: bool,
    ) -> Result<()> {
        let tree = self.link_tree(q, opening_m)?;
        let base = paths::under(root, paths::ROBOT);
        for (path, pose) in &tree {
            let parent = path.rsplit_once('/').and_then(|(p, _)| tree.iter().find(|(n, _)| n == p));
            let local = parent.map_or(*pose, |(_, parent_pose)| parent_pose.inverse() * pose);
            let entity = format!("{base}/{path}");
            let t = transform(&local);
            let logged =
                if static_ { rec.log_static(entity.as_str(), &t) } else { rec.log(entity.as_str(), &t) };
            logged.map_err(|e| log_err(&entity, e))?;
        }
        Ok(())
    }

    /// Logs the robot under `root/robot`: each link's collision shapes (static, in the link's
    /// frame, under `geometry`) at its place in the tree.
    pub fn log_shapes(&self, rec: &rerun::RecordingStream, root: &str) -> Result<()> {
        let colour = palette::color(palette::ROBOT);
        let base = paths::under(root, paths::ROBOT);
        let home = crate::robot::panda::HOME_Q;
        for (link_path, _) in self.link_tree(&home, FINGER_MAX_OPENING_M)? {
            let Some(shapes) = self.shapes.get(Self::link_name(&link_path)).filter(|s| !s.is_empty()) else {
                continue;
            };
            let path = format!("{base}/{link_path}/geometry");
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
                rec.log_static(format!("{path}/boxes"), &a).map_err(|e| log_err(&path, e))?;
            }
            if !spheres.is_empty() {
                let a = rerun::Ellipsoids3D::from_centers_and_radii(
                    spheres.iter().map(|(p, _)| centre(p)),
                    spheres.iter().map(|(_, r)| *r as f32),
                )
                .with_colors([colour])
                .with_fill_mode(rerun::FillMode::Solid);
                rec.log_static(format!("{path}/spheres"), &a).map_err(|e| log_err(&path, e))?;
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
                rec.log_static(format!("{path}/cylinders"), &a).map_err(|e| log_err(&path, e))?;
            }
        }
        Ok(())
    }

    /// Logs the arm's joint angles `q` (rad) as one series per joint under `plots/joints`, on
    /// the current time.
    pub fn log_joint_angles(&self, rec: &rerun::RecordingStream, plots: &str, q: &[f64]) -> Result<()> {
        for (j, v) in self.arm.dof_joints().zip(q) {
            let path = format!("{plots}/joints/{}", j.name);
            rec.log(path.as_str(), &rerun::Scalars::new([*v])).map_err(|e| log_err(&path, e))?;
        }
        Ok(())
    }

    /// Logs the robot in one configuration under `root/robot`, all static: its shapes, its link
    /// transforms, its joint angles and the tool centre point's pose as text.
    pub fn log(&self, rec: &rerun::RecordingStream, root: &str, q: &[f64], opening_m: f64) -> Result<()> {
        self.log_shapes(rec, root)?;
        self.log_configuration(rec, root, q, opening_m, true)?;
        let mut text = String::from("# Panda configuration\n\n| joint | angle (rad) |\n|---|---|\n");
        for (j, v) in self.arm.dof_joints().zip(q) {
            text.push_str(&format!("| {} | {v:.4} |\n", j.name));
        }
        let tree = self.link_tree(q, opening_m)?;
        if let Some((_, hand)) = tree.iter().find(|(p, _)| Self::link_name(p) == "hand") {
            let t = hand.translation.vector;
            text.push_str(&format!(
                "\nhand (the field's gripper frame) at ({:.4}, {:.4}, {:.4}) m in link0's frame; fingers open {opening_m:.3} m each\n",
                t.x, t.y, t.z
            ));
        }
        super::log_text(rec, &format!("{}/robot", paths::TEXT), text)
    }
}

/// The robot recording's layout: the arm beside its configuration.
pub fn blueprint() -> rerun::blueprint::Blueprint {
    let root = rerun::blueprint::Horizontal::new([
        super::world_view("Panda", paths::WORLD, &[]).into(),
        super::text_view("configuration", &format!("/{}/robot", paths::TEXT)).into(),
    ])
    .with_column_shares([3.0, 1.0]);
    super::blueprint(root, None)
}
