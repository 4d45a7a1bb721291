//! Rotations: Euler angles in all six orders as BVH means them, quaternions, 3×3 matrices and the
//! 6-d representation, with conversions both ways.
//!
//! Conventions (the same as ZEGGS `anim/quat.py` and scipy's upper-case, intrinsic sequences):
//! * Column vectors: `v_parent = R · v_local`.
//! * Euler order `A B C` with angles `(a, b, c)` in **radians** means `R = R_A(a) · R_B(b) · R_C(c)`:
//!   intrinsic rotations in the listed order (equivalently extrinsic C, then B, then A). In a BVH file the
//!   order is the order of a joint's rotation channels, and the angles are in degrees.
//! * Quaternions are Hamilton, unit. Internally they are [`glam::DQuat`]; [`to_wxyz`]/[`from_wxyz`] convert
//!   to and from the `(w, x, y, z)` layout of the goldens. `q_X(θ) = (cos θ/2, sin θ/2 · e_X)`.
//! * The 6-d representation is the first two columns of the rotation matrix, `[c0x, c0y, c0z, c1x, c1y, c1z]`
//!   (ZEGGS `ltxy`).

use glam::{DMat3, DQuat, DVec3};

/// The three axes of a rotation order, the first applied outermost: `[A, B, C]` means `R_A·R_B·R_C`.
/// Axes are 0 = X, 1 = Y, 2 = Z; the three must be distinct (Tait–Bryan).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct EulerOrder(pub [usize; 3]);

impl EulerOrder {
    pub const XYZ: EulerOrder = EulerOrder([0, 1, 2]);
    pub const XZY: EulerOrder = EulerOrder([0, 2, 1]);
    pub const YXZ: EulerOrder = EulerOrder([1, 0, 2]);
    pub const YZX: EulerOrder = EulerOrder([1, 2, 0]);
    pub const ZXY: EulerOrder = EulerOrder([2, 0, 1]);
    pub const ZYX: EulerOrder = EulerOrder([2, 1, 0]);
    /// All six orders.
    pub const ALL: [EulerOrder; 6] = [Self::XYZ, Self::XZY, Self::YXZ, Self::YZX, Self::ZXY, Self::ZYX];

    /// The order made of `axes` (each 0, 1 or 2, all distinct), or `None`.
    pub fn new(axes: [usize; 3]) -> Option<EulerOrder> {
        let distinct = axes[0] != axes[1] && axes[1] != axes[2] && axes[0] != axes[2];
        (distinct && axes.iter().all(|&a| a < 3)).then_some(EulerOrder(axes))
    }

    /// +1 for the cyclic orders (XYZ, YZX, ZXY), −1 for the others.
    fn parity(self) -> f64 {
        let [i, j, _] = self.0;
        if (i + 1) % 3 == j {
            1.0
        } else {
            -1.0
        }
    }
}

/// The unit vector of axis 0, 1 or 2.
pub fn axis_vector(axis: usize) -> DVec3 {
    let mut v = DVec3::ZERO;
    v[axis] = 1.0;
    v
}

/// `q_axis(angle_rad) = (cos θ/2, sin θ/2 · e_axis)`, exactly as ZEGGS `quat.from_angle_axis` builds it.
pub fn axis_quat(axis: usize, angle_rad: f64) -> DQuat {
    let (s, c) = (0.5 * angle_rad).sin_cos();
    let mut v = [0.0; 3];
    v[axis] = s;
    DQuat::from_xyzw(v[0], v[1], v[2], c)
}

/// Euler angles (radians, in `order`) to a quaternion: `q_A(a) ⊗ q_B(b) ⊗ q_C(c)`, the ZEGGS
/// `quat.from_euler` product, so the signs match ZEGGS too.
pub fn euler_to_quat(order: EulerOrder, angles_rad: [f64; 3]) -> DQuat {
    let [a, b, c] = order.0;
    axis_quat(a, angles_rad[0]) * axis_quat(b, angles_rad[1]) * axis_quat(c, angles_rad[2])
}

/// Euler angles (radians, in `order`) to a rotation matrix `R_A(a)·R_B(b)·R_C(c)`.
pub fn euler_to_mat(order: EulerOrder, angles_rad: [f64; 3]) -> DMat3 {
    let [a, b, c] = order.0;
    axis_mat(a, angles_rad[0]) * axis_mat(b, angles_rad[1]) * axis_mat(c, angles_rad[2])
}

fn axis_mat(axis: usize, angle_rad: f64) -> DMat3 {
    DMat3::from_axis_angle(axis_vector(axis), angle_rad)
}

/// Element at row `r`, column `c` of a (column-major) glam matrix.
fn el(m: &DMat3, r: usize, c: usize) -> f64 {
    m.col(c)[r]
}

/// A rotation matrix to Euler angles (radians) in `order`: `a, c ∈ (−π, π]`, `b ∈ [−π/2, π/2]`.
///
/// Stable everywhere, gimbal lock included: `b` comes from `atan2` (not `asin`), `a` from the
/// well-scaled pair of elements, and `c` from what is left once `R_A(a)·R_B(b)` is undone, so the
/// angles always reproduce `m` to rounding. At exact lock (`cos b = 0`) `c` is 0.
pub fn mat_to_euler(order: EulerOrder, m: &DMat3) -> [f64; 3] {
    let [i, j, k] = order.0;
    let s = order.parity();
    let cos_b = el(m, i, i).hypot(el(m, i, j));
    let b = (s * el(m, i, k)).atan2(cos_b);
    let a = if cos_b > 1e-12 {
        (-s * el(m, j, k)).atan2(el(m, k, k))
    } else {
        // Lock: R = R_i(a + c·…)·R_j(b); column j is R_i(a)·e_j, so it names a with c = 0.
        (s * el(m, k, j)).atan2(el(m, j, j))
    };
    let rest = axis_mat(j, b).transpose() * axis_mat(i, a).transpose() * *m;
    let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
    let c = el(&rest, k2, k1).atan2(el(&rest, k1, k1));
    [a, b, c]
}

/// The other Euler solution of the same rotation, `(a + π, π − b, c + π)` (valid in every order, since
/// `R_i(π)·R_j(π) = R_k(π)` and `R_k(π)·R_j(−b)·R_k(π) = R_j(b)`). Its middle angle lies outside
/// `[−π/2, π/2]`; angles are not wrapped.
pub fn euler_twin(angles_rad: [f64; 3]) -> [f64; 3] {
    use std::f64::consts::PI;
    [angles_rad[0] + PI, PI - angles_rad[1], angles_rad[2] + PI]
}

/// A quaternion (normalised first) to Euler angles (radians) in `order`; see [`mat_to_euler`].
pub fn quat_to_euler(order: EulerOrder, q: DQuat) -> [f64; 3] {
    mat_to_euler(order, &DMat3::from_quat(q.normalize()))
}

/// Quaternion to rotation matrix (the quaternion is normalised first).
pub fn quat_to_mat(q: DQuat) -> DMat3 {
    DMat3::from_quat(q.normalize())
}

/// Rotation matrix to unit quaternion (Shepperd's method, via glam); `w ≥ 0` is not guaranteed.
pub fn mat_to_quat(m: &DMat3) -> DQuat {
    DQuat::from_mat3(m).normalize()
}

/// `[w, x, y, z]` of a quaternion.
pub fn to_wxyz(q: DQuat) -> [f64; 4] {
    [q.w, q.x, q.y, q.z]
}

/// A quaternion from `[w, x, y, z]` (not normalised).
pub fn from_wxyz(wxyz: [f64; 4]) -> DQuat {
    DQuat::from_xyzw(wxyz[1], wxyz[2], wxyz[3], wxyz[0])
}

/// The 6-d representation: the first two columns of the rotation matrix, `[c0x, c0y, c0z, c1x, c1y, c1z]`.
pub fn mat_to_6d(m: &DMat3) -> [f64; 6] {
    let (x, y) = (m.x_axis, m.y_axis);
    [x.x, x.y, x.z, y.x, y.y, y.z]
}

/// The 6-d representation of a quaternion; see [`mat_to_6d`].
pub fn quat_to_6d(q: DQuat) -> [f64; 6] {
    mat_to_6d(&quat_to_mat(q))
}

/// A rotation matrix from a (possibly noisy) 6-d vector, as ZEGGS `txform.xform_orthogonalize_from_xy`:
/// `x = c0`, `z = x × c1`, `y = z × x`, each divided by `(‖·‖ + 1e-10)`; columns `[x y z]`.
pub fn mat_from_6d(six: [f64; 6]) -> DMat3 {
    let unit = |v: DVec3| v / (v.length() + 1e-10);
    let x_raw = DVec3::new(six[0], six[1], six[2]);
    let y_raw = DVec3::new(six[3], six[4], six[5]);
    let z = unit(x_raw.cross(y_raw));
    let x = unit(x_raw);
    let y = unit(z.cross(x));
    DMat3::from_cols(x, y, z)
}

/// A quaternion from a 6-d vector; see [`mat_from_6d`].
pub fn quat_from_6d(six: [f64; 6]) -> DQuat {
    mat_to_quat(&mat_from_6d(six))
}

/// ZEGGS `quat.unroll` over a `frames × joints` array (index `frame * joints + joint`), in place: each
/// frame's quaternion is negated where its dot product with the previous frame's (already unrolled) one
/// is negative, so every joint's track stays in one hemisphere. Frame 0 is kept as it is.
pub fn unroll(quats: &mut [DQuat], joints: usize) {
    if joints == 0 {
        return;
    }
    for t in 1..quats.len() / joints {
        for j in 0..joints {
            let prev = quats[(t - 1) * joints + j];
            let q = &mut quats[t * joints + j];
            if prev.dot(*q) < 0.0 {
                *q = -*q;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    /// Largest absolute element difference of two matrices.
    fn max_diff(a: DMat3, b: DMat3) -> f64 {
        (a - b).to_cols_array().iter().fold(0.0, |m, v| m.max(v.abs()))
    }

    /// The angle (radians) of the rotation taking `a` to `b`; 0 when they are the same rotation.
    fn angle_between(a: DQuat, b: DQuat) -> f64 {
        let d = a.normalize().conjugate() * b.normalize();
        2.0 * d.xyz().length().atan2(d.w.abs())
    }

    /// A deterministic spread of angle triples, plus every gimbal-lock neighbourhood.
    fn samples() -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        let mut x = 0.12345_f64;
        for _ in 0..300 {
            let mut next = || {
                x = (x * 7919.0 + 0.421).fract();
                (x - 0.5) * 2.0 * PI
            };
            out.push([next(), next() * 0.5, next()]);
        }
        for b in [FRAC_PI_2, -FRAC_PI_2] {
            for d in [0.0, 1e-15, -1e-13, 1e-10, 1e-8, -1e-6, 1e-4] {
                out.push([0.7, b + d, -1.9]);
                out.push([-2.5, b - d, 0.3]);
            }
        }
        out
    }

    #[test]
    fn euler_quat_and_matrix_agree_in_every_order() {
        for order in EulerOrder::ALL {
            for e in samples() {
                let q = euler_to_quat(order, e);
                let m = euler_to_mat(order, e);
                assert!(max_diff(quat_to_mat(q), m) < 1e-14, "{order:?} {e:?}");
            }
        }
    }

    #[test]
    fn bvh_order_is_intrinsic_first_channel_outermost() {
        // CHANNELS Zrotation Yrotation Xrotation = 90 0 0 followed by a second rotation about the
        // rotated frame's X: the first channel's rotation acts last on vectors (R = Rz·Ry·Rx).
        let q = euler_to_quat(EulerOrder::ZYX, [FRAC_PI_2, 0.0, FRAC_PI_2]);
        // Rx(90) maps y to z, then Rz(90) leaves z alone.
        assert!((q * DVec3::Y - DVec3::Z).length() < 1e-15);
        // Rx(90) maps z to −y, then Rz(90) maps −y to +x.
        assert!((q * DVec3::Z - DVec3::X).length() < 1e-15);
    }

    #[test]
    fn euler_round_trips_in_every_order_including_gimbal_lock() {
        for order in EulerOrder::ALL {
            for e in samples() {
                let q = euler_to_quat(order, e);
                let back = quat_to_euler(order, q);
                let err = angle_between(q, euler_to_quat(order, back));
                assert!(err < 1e-12, "{order:?} {e:?} -> {back:?}: {err}");
                assert!(back[1].abs() <= FRAC_PI_2 + 1e-15);
            }
        }
    }

    #[test]
    fn the_twin_solution_is_the_same_rotation() {
        for order in EulerOrder::ALL {
            for e in samples() {
                let err = angle_between(euler_to_quat(order, e), euler_to_quat(order, euler_twin(e)));
                assert!(err < 1e-12, "{order:?} {e:?}");
            }
        }
    }

    #[test]
    fn angles_away_from_lock_come_back_exactly() {
        let e = [0.3, -0.4, 1.2];
        for order in EulerOrder::ALL {
            let back = quat_to_euler(order, euler_to_quat(order, e));
            for k in 0..3 {
                assert!((back[k] - e[k]).abs() < 1e-13, "{order:?}: {back:?}");
            }
        }
    }

    #[test]
    fn exact_gimbal_lock_puts_everything_in_the_first_angle() {
        let e = [0.5, FRAC_PI_2, 0.25];
        let back = quat_to_euler(EulerOrder::XYZ, euler_to_quat(EulerOrder::XYZ, e));
        assert!(back[2].abs() < 1e-7, "{back:?}");
        assert!((back[0] - 0.75).abs() < 1e-7, "{back:?}");
    }

    #[test]
    fn matrix_quat_6d_conversions_round_trip() {
        for e in samples() {
            let q = euler_to_quat(EulerOrder::ZXY, e);
            let m = quat_to_mat(q);
            assert!(angle_between(q, mat_to_quat(&m)) < 1e-12);
            assert!(max_diff(mat_from_6d(mat_to_6d(&m)), m) < 1e-9);
            assert!(angle_between(q, quat_from_6d(quat_to_6d(q))) < 1e-9);
            assert_eq!(from_wxyz(to_wxyz(q)), q);
        }
    }

    #[test]
    fn six_d_orthogonalises_noisy_input() {
        let m = mat_from_6d([2.0, 0.1, 0.0, 0.3, 3.0, 0.0]);
        assert!(max_diff(m.transpose() * m, DMat3::IDENTITY) < 1e-9);
        assert!((m.determinant() - 1.0).abs() < 1e-9);
        assert!((m.x_axis - DVec3::new(2.0, 0.1, 0.0).normalize()).length() < 1e-9);
    }

    #[test]
    fn unroll_flips_to_the_previous_hemisphere() {
        let a = DQuat::from_rotation_z(0.1);
        let b = -DQuat::from_rotation_z(0.2);
        let c = DQuat::from_rotation_z(0.3);
        let mut qs = vec![a, c, b, b, c, c];
        unroll(&mut qs, 2);
        assert_eq!(qs, vec![a, c, -b, -b, c, c]);
    }

    #[test]
    fn order_validation() {
        assert_eq!(EulerOrder::new([2, 1, 0]), Some(EulerOrder::ZYX));
        assert_eq!(EulerOrder::new([2, 2, 0]), None);
        assert_eq!(EulerOrder::new([3, 1, 0]), None);
    }
}
