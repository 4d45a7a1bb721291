//! Quaternion helpers of the ZeroEGGS pipeline (`anim/quat.py`, `anim/txform.py`) that have no
//! general-purpose twin in [`crate::rotation`]. Quaternions are glam `DQuat` (Hamilton product).
//!
//! Some of them are written for non-unit quaternions on purpose: DSG decodes the predicted root rotation
//! without normalising it, and these reproduce what `quat.mul_vec`/`quat.to_euler` then compute.

use glam::{DQuat, DVec3};

/// Rotation taking direction `x` to direction `y`, not normalised: `[|x||y| + x·y, x × y]`
/// (`quat.between`).
pub fn between(x: DVec3, y: DVec3) -> DQuat {
    let v = x.cross(y);
    DQuat::from_xyzw(v.x, v.y, v.z, (x.length_squared() * y.length_squared()).sqrt() + x.dot(y))
}

/// `q` or `−q`, whichever has w > 0 (`quat.abs`; w = 0 gives `−q`).
pub fn positive_w(q: DQuat) -> DQuat {
    if q.w > 0.0 {
        q
    } else {
        -q
    }
}

/// Scaled-axis vector (angle × unit axis, radians) of a unit quaternion: `2 log(q)` (`quat.to_helical`,
/// with its eps 1e-5 below which the vector part is taken as it is).
pub fn helical(q: DQuat) -> DVec3 {
    let v = DVec3::new(q.x, q.y, q.z);
    let length = v.length();
    let half_angle = if length < 1e-5 { 1.0 } else { length.atan2(q.w) / length };
    2.0 * half_angle * v
}

/// `quat.mul_vec`: `v + w t + u × t` with `t = 2 u × v`. Equals the rotation of `v` for a unit `q`;
/// for a non-unit `q` it is what the peers compute (glam's `q * v` would scale by |q|² instead).
pub fn mul_vec(q: DQuat, v: DVec3) -> DVec3 {
    let u = DVec3::new(q.x, q.y, q.z);
    let t = 2.0 * u.cross(v);
    v + q.w * t + u.cross(t)
}

/// A 3×3 matrix, row-major: `m[row][col]`.
pub type Mat3Rows = [[f64; 3]; 3];

/// `txform.xform_orthogonalize_from_xy`: from the first two columns `c0`, `c1` of a (noisy) rotation
/// matrix, the orthonormal matrix with columns x = c0, z = x × c1, y = z × x, each divided by
/// `|·| + 1e-10`.
pub fn orthogonalize_from_xy(c0: DVec3, c1: DVec3) -> Mat3Rows {
    let z = c0.cross(c1);
    let y = z.cross(c0);
    let unit = |a: DVec3| a / (a.length() + 1e-10);
    let (x, y, z) = (unit(c0), unit(y), unit(z));
    [[x.x, y.x, z.x], [x.y, y.y, z.y], [x.z, y.z, z.z]]
}

/// `quat.from_xform`: the quaternion of a rotation matrix by Shepperd's method, with the peers' branch
/// choice (trace > 0, else the largest diagonal element) and their eps 1e-10 under the square roots.
pub fn from_xform(m: &Mat3Rows) -> DQuat {
    let eps = 1e-10;
    let trace = m[0][0] + m[1][1] + m[2][2];
    let (w, x, y, z) = if trace > 0.0 {
        let s = 0.5 / (trace + 1.0).max(eps).sqrt();
        (0.25 / s, s * (m[2][1] - m[1][2]), s * (m[0][2] - m[2][0]), s * (m[1][0] - m[0][1]))
    } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
        let s = 2.0 * (1.0 + m[0][0] - m[1][1] - m[2][2]).max(eps).sqrt();
        ((m[2][1] - m[1][2]) / s, 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s)
    } else if m[1][1] > m[2][2] {
        let s = 2.0 * (1.0 + m[1][1] - m[0][0] - m[2][2]).max(eps).sqrt();
        ((m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s)
    } else {
        let s = 2.0 * (1.0 + m[2][2] - m[0][0] - m[1][1]).max(eps).sqrt();
        ((m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s)
    };
    DQuat::from_xyzw(x, y, z, w)
}

/// `quat.to_euler(q, 'zyx')`, radians, as (Z, Y, X): the angles with R = Rz·Ry·Rx for a unit `q`. The
/// formula is used as the peers write it (`1 − 2(y² + z²)`, not `w² + x² − y² − z²`), so a non-unit
/// `q` gives their numbers.
pub fn to_euler_zyx(q: DQuat) -> [f64; 3] {
    let (w, x, y, z) = (q.w, q.x, q.y, q.z);
    [
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z)),
        (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin(),
        (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_rotations() -> Vec<DQuat> {
        let mut out = vec![DQuat::IDENTITY, DQuat::from_rotation_y(std::f64::consts::PI)];
        for i in 0..40 {
            let a = i as f64 * 0.37;
            let axis = DVec3::new(a.sin(), (1.3 * a).cos(), 0.4 + a.cos()).normalize();
            out.push(DQuat::from_axis_angle(axis, -3.1 + i as f64 * 0.155));
        }
        out
    }

    #[test]
    fn matrix_round_trip_through_orthogonalisation_and_shepperd() {
        for q in sample_rotations() {
            let m = glam::DMat3::from_quat(q);
            let rows = orthogonalize_from_xy(m.x_axis, m.y_axis);
            let back = from_xform(&rows);
            // The peers' `+ 1e-10` in the normalisation shrinks the quaternion by about 4e-11.
            assert!(back.dot(q).abs() > 1.0 - 1e-9, "{q:?} -> {back:?}");
            assert!((back.length() - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn helical_and_mul_vec_agree_with_glam_for_unit_quaternions() {
        for q in sample_rotations() {
            let v = DVec3::new(0.3, -1.2, 2.0);
            assert!((mul_vec(q, v) - q * v).length() < 1e-12);
            let (axis, angle) = positive_w(q).to_axis_angle();
            assert!((helical(positive_w(q)) - axis * angle).length() < 1e-9, "{q:?}");
        }
    }

    #[test]
    fn between_is_a_yaw_for_ground_directions_and_euler_reproduces_zyx() {
        let fwd = DVec3::new(0.6, 0.0, 0.8);
        let q = between(DVec3::Z, fwd).normalize();
        assert!(q.x.abs() < 1e-15 && q.z.abs() < 1e-15);
        assert!((q * DVec3::Z - fwd).length() < 1e-12);
        let (ez, ey, ex) = (0.3, -0.7, 1.1);
        let q = DQuat::from_rotation_z(ez) * DQuat::from_rotation_y(ey) * DQuat::from_rotation_x(ex);
        let e = to_euler_zyx(q);
        assert!((e[0] - ez).abs() < 1e-12 && (e[1] - ey).abs() < 1e-12 && (e[2] - ex).abs() < 1e-12, "{e:?}");
    }
}
