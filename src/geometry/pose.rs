//! Rigid transforms: construction from and conversion to the forms files and tools use.

use nalgebra::{Isometry3, Matrix4, Quaternion, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::{Error, Result};

/// A rigid transform, child frame to parent frame.
pub type Pose = Isometry3<f64>;

/// Tolerance on `|q| - 1` and on `R^T R - I` when reading rotations from outside: 1e-6, which
/// double precision as written meets, and single precision too (its rounding of a unit
/// quaternion stays below 2e-7); within it a quaternion is normalised.
pub const UNIT_QUATERNION_TOLERANCE: f64 = 1e-6;
const UNIT_TOL: f64 = UNIT_QUATERNION_TOLERANCE;

/// A pose from a position (m) and a w-first quaternion, which must be unit length within 1e-6
/// (it is then renormalised, unless it is unit to rounding already: a pose written and read
/// back is then bit-identical). `what` names the input in the error.
pub fn from_pos_quat_wxyz(what: &str, pos: [f64; 3], q: [f64; 4]) -> Result<Pose> {
    if !pos.iter().chain(q.iter()).all(|v| v.is_finite()) {
        return Err(Error::invalid(what, format!("non-finite pose: pos {pos:?}, quat {q:?}")));
    }
    let quat = Quaternion::new(q[0], q[1], q[2], q[3]);
    let n = quat.norm();
    if (n - 1.0).abs() > UNIT_TOL {
        return Err(Error::invalid(what, format!("quaternion {q:?} has norm {n}, not 1")));
    }
    let rot = if (n - 1.0).abs() <= 4.0 * f64::EPSILON {
        UnitQuaternion::new_unchecked(quat)
    } else {
        UnitQuaternion::new_normalize(quat)
    };
    Ok(Isometry3::from_parts(Translation3::new(pos[0], pos[1], pos[2]), rot))
}

/// A pose's position (m) and w-first unit quaternion.
pub fn to_pos_quat_wxyz(pose: &Pose) -> ([f64; 3], [f64; 4]) {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    ([t.x, t.y, t.z], [q.w, q.i, q.j, q.k])
}

/// A pose from its 7 numbers (position, quaternion w x y z; the form the field takes), the
/// quaternion normalised.
pub fn from_raw(p: &[f64; 7]) -> Result<Pose> {
    let q = Quaternion::new(p[3], p[4], p[5], p[6]);
    if !p.iter().all(|v| v.is_finite()) || q.norm() < 1e-9 {
        return Err(Error::invalid("pose", format!("{p:?} is not a pose")));
    }
    Ok(Pose::from_parts(Translation3::new(p[0], p[1], p[2]), UnitQuaternion::new_normalize(q)))
}

/// The 7 numbers of a pose: position, quaternion w x y z.
pub fn to_raw(pose: &Pose) -> [f64; 7] {
    let (t, q) = to_pos_quat_wxyz(pose);
    [t[0], t[1], t[2], q[0], q[1], q[2], q[3]]
}

/// A pose from a homogeneous 4x4 matrix, whose rotation block must be orthonormal with
/// determinant +1 (within 1e-6) and whose last row must be (0, 0, 0, 1).
pub fn from_matrix(what: &str, m: &Matrix4<f64>) -> Result<Pose> {
    if !m.iter().all(|v| v.is_finite()) {
        return Err(Error::invalid(what, "non-finite entries in the 4x4 transform"));
    }
    let last = m.row(3);
    if (last - nalgebra::RowVector4::new(0.0, 0.0, 0.0, 1.0)).abs().max() > UNIT_TOL {
        return Err(Error::invalid(what, format!("last row of the 4x4 transform is {last}, not (0 0 0 1)")));
    }
    let r = m.fixed_view::<3, 3>(0, 0).into_owned();
    let ortho = (r.transpose() * r - nalgebra::Matrix3::identity()).abs().max();
    if ortho > UNIT_TOL || r.determinant() < 0.0 {
        return Err(Error::invalid(
            what,
            format!(
                "rotation block is not a rotation (|R^T R - I| = {ortho:.2e}, det = {:.4})",
                r.determinant()
            ),
        ));
    }
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(Isometry3::from_parts(Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]), rot))
}

/// The homogeneous 4x4 matrix of a pose.
pub fn to_matrix(pose: &Pose) -> Matrix4<f64> {
    pose.to_homogeneous()
}

/// A pure rotation by `angle_rad` about z.
pub fn rot_z(angle_rad: f64) -> Pose {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle_rad),
    )
}

/// A pose from URDF's origin convention: translation `xyz` and fixed-axis roll-pitch-yaw
/// (`R = Rz(yaw) Ry(pitch) Rx(roll)`).
pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// The URDF roll-pitch-yaw of a rotation (inverse of [`from_xyz_rpy`]'s rotation part).
pub fn to_rpy(rot: &UnitQuaternion<f64>) -> [f64; 3] {
    let (r, p, y) = rot.euler_angles();
    [r, p, y]
}

/// The angle of the rotation between two poses, in radians (0..pi).
pub fn rotation_angle_between(a: &Pose, b: &Pose) -> f64 {
    a.rotation.angle_to(&b.rotation)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pos_quat_round_trip() {
        let p = from_pos_quat_wxyz("p", [0.1, -0.2, 0.3], [0.5, 0.5, -0.5, 0.5]).unwrap();
        let (pos, q) = to_pos_quat_wxyz(&p);
        assert_eq!(pos, [0.1, -0.2, 0.3]);
        for (a, b) in q.iter().zip([0.5, 0.5, -0.5, 0.5]) {
            assert!((a - b).abs() < 1e-15);
        }
    }

    #[test]
    fn bad_quaternions_and_matrices_are_refused() {
        let e = from_pos_quat_wxyz("grasp 3", [0.0; 3], [1.0, 1.0, 0.0, 0.0]).unwrap_err().to_string();
        assert!(e.contains("grasp 3") && e.contains("norm"), "{e}");
        let e = from_pos_quat_wxyz("q", [f64::NAN, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]).unwrap_err().to_string();
        assert!(e.contains("non-finite"), "{e}");
        let mut m = Matrix4::identity();
        m[(0, 0)] = -1.0; // a reflection
        let e = from_matrix("row 7", &m).unwrap_err().to_string();
        assert!(e.contains("row 7") && e.contains("not a rotation"), "{e}");
    }

    #[test]
    fn matrix_round_trip_and_rpy_convention() {
        let p = from_xyz_rpy([0.1, 0.2, 0.3], [0.3, -0.4, 1.2]);
        let back = from_matrix("m", &to_matrix(&p)).unwrap();
        assert!((back.to_homogeneous() - p.to_homogeneous()).abs().max() < 1e-12);
        // URDF: R = Rz(y) Ry(p) Rx(r).
        let expect = Rotation3::from_axis_angle(&Vector3::z_axis(), 1.2)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), -0.4)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), 0.3);
        assert!((p.rotation.to_rotation_matrix().matrix() - expect.matrix()).abs().max() < 1e-12);
        let rpy = to_rpy(&p.rotation);
        assert!((rpy[0] - 0.3).abs() < 1e-12 && (rpy[1] + 0.4).abs() < 1e-12 && (rpy[2] - 1.2).abs() < 1e-12);
    }
}
