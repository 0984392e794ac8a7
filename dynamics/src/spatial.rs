//! Spatial algebra in the world frame, Featherstone/Pinocchio style.
//!
//! Motions and forces are 6-vectors `[linear; angular]`. A world-frame motion is the
//! velocity of the (fictitious) body point at the world origin plus the angular velocity;
//! a world-frame force is the force plus the moment about the world origin.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

pub type Vec3 = Vector3<f64>;
pub type Mat3 = Matrix3<f64>;
pub type Vec6 = Vector6<f64>;
pub type Mat6 = Matrix6<f64>;

/// `hat(a) b = a × b`.
#[inline]
pub fn hat(a: &Vec3) -> Mat3 {
    Mat3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Inverse of [`hat`] (the skew-symmetric part is used).
#[inline]
pub fn vee(m: &Mat3) -> Vec3 {
    Vec3::new(0.5 * (m[(2, 1)] - m[(1, 2)]), 0.5 * (m[(0, 2)] - m[(2, 0)]), 0.5 * (m[(1, 0)] - m[(0, 1)]))
}

#[inline]
pub fn lin(m: &Vec6) -> Vec3 {
    Vec3::new(m[0], m[1], m[2])
}

#[inline]
pub fn ang(m: &Vec6) -> Vec3 {
    Vec3::new(m[3], m[4], m[5])
}

#[inline]
pub fn join(l: &Vec3, a: &Vec3) -> Vec6 {
    Vec6::new(l.x, l.y, l.z, a.x, a.y, a.z)
}

/// Motion cross product `a × b` (both motions).
#[inline]
pub fn motion_cross(a: &Vec6, b: &Vec6) -> Vec6 {
    let (v, w) = (lin(a), ang(a));
    let (v2, w2) = (lin(b), ang(b));
    join(&(w.cross(&v2) + v.cross(&w2)), &w.cross(&w2))
}

/// Force cross product `a ×* f` (a motion, f a force).
#[inline]
pub fn force_cross(a: &Vec6, f: &Vec6) -> Vec6 {
    let (v, w) = (lin(a), ang(a));
    let (fl, fa) = (lin(f), ang(f));
    join(&w.cross(&fl), &(w.cross(&fa) + v.cross(&fl)))
}

/// Matrix of `b ↦ a × b`.
pub fn motion_cross_matrix(a: &Vec6) -> Mat6 {
    let (wh, vh) = (hat(&ang(a)), hat(&lin(a)));
    let mut m = Mat6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&wh);
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&vh);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&wh);
    m
}

/// Matrix of `f ↦ a ×* f`.
pub fn force_cross_matrix(a: &Vec6) -> Mat6 {
    let (wh, vh) = (hat(&ang(a)), hat(&lin(a)));
    let mut m = Mat6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&wh);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&vh);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&wh);
    m
}

/// Matrix of `x ↦ x ×* h` for a fixed force `h` (Pinocchio's `addForceCrossMatrix`).
pub fn force_cross_matrix_bar(h: &Vec6) -> Mat6 {
    let (hl, ha) = (hat(&lin(h)), hat(&ang(h)));
    let mut m = Mat6::zeros();
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-hl));
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-hl));
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-ha));
    m
}

/// World-frame spatial inertia (6×6, `[linear; angular]`) of a body with mass `m`,
/// centre of mass `c` and rotational inertia `ic` about the CoM, both in world coordinates.
#[inline]
pub fn spatial_inertia(m: f64, c: &Vec3, ic: &Mat3) -> Mat6 {
    let (x, y, z) = (c.x, c.y, c.z);
    let (mx, my, mz) = (m * x, m * y, m * z);
    // I_c − m hat(c)² = I_c + m (|c|² I − c cᵀ)
    let (xx, yy, zz) = (mx * x, my * y, mz * z);
    let (xy, xz, yz) = (mx * y, mx * z, my * z);
    let i00 = ic[(0, 0)] + yy + zz;
    let i11 = ic[(1, 1)] + xx + zz;
    let i22 = ic[(2, 2)] + xx + yy;
    let i01 = ic[(0, 1)] - xy;
    let i02 = ic[(0, 2)] - xz;
    let i12 = ic[(1, 2)] - yz;
    #[rustfmt::skip]
    let out = Mat6::new(
        m,   0.0, 0.0, 0.0,  mz, -my,
        0.0, m,   0.0, -mz, 0.0,  mx,
        0.0, 0.0, m,    my, -mx, 0.0,
        0.0, -mz,  my, i00, i01, i02,
        mz,  0.0, -mx, i01, i11, i12,
        -my,  mx, 0.0, i02, i12, i22,
    );
    out
}

/// Rotation by `angle` about the unit vector `axis` (Rodrigues).
#[inline]
pub fn axis_angle(axis: &Vec3, angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    let k = hat(axis);
    Mat3::identity() + k * s + k * k * (1.0 - c)
}

/// Rotation about x by `angle`.
pub fn rot_x(angle: f64) -> Mat3 {
    axis_angle(&Vec3::x(), angle)
}
/// Rotation about y by `angle`.
pub fn rot_y(angle: f64) -> Mat3 {
    axis_angle(&Vec3::y(), angle)
}
/// Rotation about z by `angle`.
pub fn rot_z(angle: f64) -> Mat3 {
    axis_angle(&Vec3::z(), angle)
}

/// URDF `rpy` (fixed-axis roll, pitch, yaw): `R = Rz(y) Ry(p) Rx(r)`.
pub fn rpy(r: f64, p: f64, y: f64) -> Mat3 {
    rot_z(y) * rot_y(p) * rot_x(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_matrices_match_cross_products() {
        let a = Vec6::new(0.3, -1.2, 0.7, 0.4, 2.0, -0.5);
        let b = Vec6::new(-0.9, 0.1, 1.3, -0.6, 0.2, 0.8);
        assert!((motion_cross_matrix(&a) * b - motion_cross(&a, &b)).norm() < 1e-14);
        assert!((force_cross_matrix(&a) * b - force_cross(&a, &b)).norm() < 1e-14);
        assert!((force_cross_matrix_bar(&b) * a - force_cross(&a, &b)).norm() < 1e-14);
        // ×* = −(×)ᵀ
        assert!((force_cross_matrix(&a) + motion_cross_matrix(&a).transpose()).norm() < 1e-14);
        let v = Vec3::new(0.2, -0.4, 1.1);
        assert!((vee(&hat(&v)) - v).norm() < 1e-15);
    }

    #[test]
    fn rodrigues_is_a_rotation() {
        let r = axis_angle(&Vec3::new(1.0, 2.0, -0.5).normalize(), 1.3);
        assert!((r.transpose() * r - Mat3::identity()).norm() < 1e-15);
        assert!((r.determinant() - 1.0).abs() < 1e-15);
        assert!((rpy(0.3, 0.0, 0.0) - rot_x(0.3)).norm() < 1e-15);
    }
}
