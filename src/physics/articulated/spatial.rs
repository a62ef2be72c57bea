//! 6-D spatial algebra (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 2) on
//! nalgebra's fixed-size 3-vectors and 3×3 matrices: nothing here allocates.
//!
//! Conventions, Featherstone's throughout: a motion vector is `[ω; v]` (angular velocity,
//! then the velocity of the body-fixed point at the frame origin), a force vector is
//! `[n; f]` (moment about the frame origin, then force), both in the coordinates of one
//! body frame. Motions and forces are distinct types so that a force cannot be transformed
//! like a motion by mistake.

use nalgebra::{Isometry3, Matrix3, Vector3};
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// The cross-product matrix `[a]×`, so that `skew(a) * b == a × b`.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// A spatial motion vector `[ω; v]`: rad/s and m/s (or rad/s² and m/s² for an
/// acceleration).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    /// Angular part ω.
    pub ang: Vector3<f64>,
    /// Linear part: the velocity of the body-fixed point at the frame origin.
    pub lin: Vector3<f64>,
}

/// A spatial force vector `[n; f]`: N·m about the frame origin and N (also used for
/// momenta and for the columns `I·S` of the algorithms, which transform like forces).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Force {
    /// Moment about the frame origin.
    pub ang: Vector3<f64>,
    /// Force.
    pub lin: Vector3<f64>,
}

impl Motion {
    /// The zero motion.
    pub fn zero() -> Self {
        Self::default()
    }

    /// A motion from its angular and linear parts.
    pub fn new(ang: Vector3<f64>, lin: Vector3<f64>) -> Self {
        Motion { ang, lin }
    }

    /// The motion cross product `self × m` (Featherstone eq. 2.31).
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            ang: self.ang.cross(&m.ang),
            lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang),
        }
    }

    /// The force cross product `self ×* f` (Featherstone eq. 2.32).
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin),
            lin: self.ang.cross(&f.lin),
        }
    }

    /// The scalar product with a force (power, W, for a velocity).
    pub fn dot(&self, f: &Force) -> f64 {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }
}

impl Force {
    /// The zero force.
    pub fn zero() -> Self {
        Self::default()
    }

    /// A force from its moment and force parts.
    pub fn new(ang: Vector3<f64>, lin: Vector3<f64>) -> Self {
        Force { ang, lin }
    }
}

macro_rules! linear_ops {
    ($t:ty) => {
        impl Add for $t {
            type Output = $t;
            fn add(self, o: $t) -> $t {
                Self {
                    ang: self.ang + o.ang,
                    lin: self.lin + o.lin,
                }
            }
        }
        impl Sub for $t {
            type Output = $t;
            fn sub(self, o: $t) -> $t {
                Self {
                    ang: self.ang - o.ang,
                    lin: self.lin - o.lin,
                }
            }
        }
        impl AddAssign for $t {
            fn add_assign(&mut self, o: $t) {
                self.ang += o.ang;
                self.lin += o.lin;
            }
        }
        impl SubAssign for $t {
            fn sub_assign(&mut self, o: $t) {
                self.ang -= o.ang;
                self.lin -= o.lin;
            }
        }
        impl Neg for $t {
            type Output = $t;
            fn neg(self) -> $t {
                Self {
                    ang: -self.ang,
                    lin: -self.lin,
                }
            }
        }
        impl Mul<f64> for $t {
            type Output = $t;
            fn mul(self, s: f64) -> $t {
                Self {
                    ang: self.ang * s,
                    lin: self.lin * s,
                }
            }
        }
    };
}
linear_ops!(Motion);
linear_ops!(Force);

/// A Plücker coordinate transform `ᴮX_A` from frame A to frame B, stored as Featherstone
/// does (§2.8): `e` rotates A coordinates into B coordinates and `r` is the position of
/// B's origin in A coordinates. Applying it costs two 3×3 products, not a 6×6 one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Rotation from A coordinates to B coordinates (`v_B = e · v_A`).
    pub e: Matrix3<f64>,
    /// Origin of B in A coordinates, m.
    pub r: Vector3<f64>,
}

impl Default for Transform {
    fn default() -> Self {
        Self::identity()
    }
}

impl Transform {
    /// The identity transform.
    pub fn identity() -> Self {
        Transform {
            e: Matrix3::identity(),
            r: Vector3::zeros(),
        }
    }

    /// `ᴮX_A` from the pose of B in A (`p_A = R·p_B + t`, as an `Isometry3` says it).
    pub fn from_pose(pose_b_in_a: &Isometry3<f64>) -> Self {
        Transform {
            e: pose_b_in_a
                .rotation
                .to_rotation_matrix()
                .into_inner()
                .transpose(),
            r: pose_b_in_a.translation.vector,
        }
    }

    /// `ᴮX_A · m` for a motion in A coordinates.
    pub fn apply_motion(&self, m: &Motion) -> Motion {
        Motion {
            ang: self.e * m.ang,
            lin: self.e * (m.lin - self.r.cross(&m.ang)),
        }
    }

    /// `ᴮX*_A · f` for a force in A coordinates.
    pub fn apply_force(&self, f: &Force) -> Force {
        Force {
            ang: self.e * (f.ang - self.r.cross(&f.lin)),
            lin: self.e * f.lin,
        }
    }

    /// `ᴬX_B · m` (the inverse) for a motion in B coordinates.
    pub fn inv_apply_motion(&self, m: &Motion) -> Motion {
        let ang = self.e.tr_mul(&m.ang);
        Motion {
            ang,
            lin: self.e.tr_mul(&m.lin) + self.r.cross(&ang),
        }
    }

    /// `ᴬX*_B · f = (ᴮX_A)ᵀ · f` for a force in B coordinates: how a child's force reaches
    /// its parent in the backward passes.
    pub fn inv_apply_force(&self, f: &Force) -> Force {
        let lin = self.e.tr_mul(&f.lin);
        Force {
            ang: self.e.tr_mul(&f.ang) + self.r.cross(&lin),
            lin,
        }
    }

    /// `(ᴮX_A)ᵀ · I_B · ᴮX_A`: a spatial inertia in B coordinates expressed in A
    /// coordinates (Featherstone eq. 2.66), by blocks.
    pub fn inertia_to_parent(&self, i: &Inertia) -> Inertia {
        // First rotate every block into A's axes, then shift the reference point from B's
        // origin to A's by r (the translation xlt(r) of eq. 2.28 written out). The products
        // with [r]× are taken row by row as cross products (18 multiplications, not 27): this
        // is the innermost call of the ABA's backward pass.
        let a = self.e.tr_mul(&(i.a * self.e));
        let b = self.e.tr_mul(&(i.b * self.e));
        let c = self.e.tr_mul(&(i.c * self.e));
        let b_rx = mul_skew(&b, &self.r);
        // [r]×·c = −(c·[r]×)ᵀ for a symmetric c.
        let rx_c = -mul_skew(&c, &self.r).transpose();
        Inertia {
            a: a - b_rx - b_rx.transpose() - mul_skew(&rx_c, &self.r),
            b: b + rx_c,
            c,
        }
    }
}

/// `Eᵀ·S·E` for a symmetric S (a rotational inertia into other axes), from the upper
/// triangle of the product: the lower is its mirror, so the result is exactly symmetric.
pub fn rotate_symmetric(e: &Matrix3<f64>, s: &Matrix3<f64>) -> Matrix3<f64> {
    let t = s * e;
    let entry =
        |i: usize, j: usize| e[(0, i)] * t[(0, j)] + e[(1, i)] * t[(1, j)] + e[(2, i)] * t[(2, j)];
    let (m00, m01, m02) = (entry(0, 0), entry(0, 1), entry(0, 2));
    let (m11, m12, m22) = (entry(1, 1), entry(1, 2), entry(2, 2));
    Matrix3::new(m00, m01, m02, m01, m11, m12, m02, m12, m22)
}

/// `m·[r]×`: row i of the product is row i of m crossed with r.
fn mul_skew(m: &Matrix3<f64>, r: &Vector3<f64>) -> Matrix3<f64> {
    let row = |i: usize| {
        let (x0, x1, x2) = (m[(i, 0)], m[(i, 1)], m[(i, 2)]);
        [
            x1 * r[2] - x2 * r[1],
            x2 * r[0] - x0 * r[2],
            x0 * r[1] - x1 * r[0],
        ]
    };
    let (r0, r1, r2) = (row(0), row(1), row(2));
    Matrix3::new(
        r0[0], r0[1], r0[2], r1[0], r1[1], r1[2], r2[0], r2[1], r2[2],
    )
}

/// A symmetric 6×6 spatial (or articulated-body) inertia by 3×3 blocks,
/// `[a b; bᵀ c]` in `[ω; v]` ordering: kg·m², kg·m and kg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    /// Rotational block (symmetric), kg·m².
    pub a: Matrix3<f64>,
    /// Coupling block, kg·m.
    pub b: Matrix3<f64>,
    /// Translational block (symmetric), kg.
    pub c: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl Inertia {
    /// The zero inertia.
    pub fn zero() -> Self {
        Inertia {
            a: Matrix3::zeros(),
            b: Matrix3::zeros(),
            c: Matrix3::zeros(),
        }
    }

    /// The spatial inertia of a rigid body about the frame origin (Featherstone eq. 2.63):
    /// mass `mass_kg`, centre of mass `com_m` and rotational inertia `inertia_com_kgm2`
    /// about the centre of mass, all in this frame. The full tensor is used as given.
    pub fn rigid(mass_kg: f64, com_m: &Vector3<f64>, inertia_com_kgm2: &Matrix3<f64>) -> Self {
        let cx = skew(com_m);
        Inertia {
            a: inertia_com_kgm2 - mass_kg * cx * cx,
            b: mass_kg * cx,
            c: Matrix3::identity() * mass_kg,
        }
    }

    /// [`Inertia::rigid`] written out by entries (the ABA forms one per body per
    /// evaluation): `a = I_c + m·(|c|²·1 − c·cᵀ)`, `b = m·[c]×`, `c = m·1`, each symmetric
    /// block from its six distinct entries, so it is exactly symmetric.
    pub fn rigid_symmetric(
        mass_kg: f64,
        com_m: &Vector3<f64>,
        inertia_com_kgm2: &Matrix3<f64>,
    ) -> Self {
        let (m, c, ic) = (mass_kg, com_m, inertia_com_kgm2);
        let (x, y, z) = (c.x, c.y, c.z);
        let (mx, my, mz) = (m * x, m * y, m * z);
        let a00 = ic[(0, 0)] + my * y + mz * z;
        let a11 = ic[(1, 1)] + mx * x + mz * z;
        let a22 = ic[(2, 2)] + mx * x + my * y;
        let a01 = ic[(0, 1)] - mx * y;
        let a02 = ic[(0, 2)] - mx * z;
        let a12 = ic[(1, 2)] - my * z;
        Inertia {
            a: Matrix3::new(a00, a01, a02, a01, a11, a12, a02, a12, a22),
            b: Matrix3::new(0.0, -mz, my, mz, 0.0, -mx, -my, mx, 0.0),
            c: Matrix3::from_diagonal_element(m),
        }
    }

    /// `I · m`: the momentum of a motion (a force vector).
    pub fn mul_motion(&self, m: &Motion) -> Force {
        Force {
            ang: self.a * m.ang + self.b * m.lin,
            lin: self.b.tr_mul(&m.ang) + self.c * m.lin,
        }
    }

    /// `self − u·uᵀ/d`: the articulated inertia a joint passes on (Featherstone eq. 7.23),
    /// with `u = I·S` and `d = Sᵀ·I·S`.
    pub fn minus_rank_one(&self, u: &Force, d: f64) -> Inertia {
        let inv = 1.0 / d;
        Inertia {
            a: self.a - u.ang * u.ang.transpose() * inv,
            b: self.b - u.ang * u.lin.transpose() * inv,
            c: self.c - u.lin * u.lin.transpose() * inv,
        }
    }
}

impl Add for Inertia {
    type Output = Inertia;
    fn add(self, o: Inertia) -> Inertia {
        Inertia {
            a: self.a + o.a,
            b: self.b + o.b,
            c: self.c + o.c,
        }
    }
}

impl AddAssign for Inertia {
    fn add_assign(&mut self, o: Inertia) {
        self.a += o.a;
        self.b += o.b;
        self.c += o.c;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix6, Translation3, UnitQuaternion, Vector6};

    fn m6(i: &Inertia) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&i.a);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&i.b);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&i.b.transpose());
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&i.c);
        m
    }

    /// The dense 6×6 Plücker matrix of eq. 2.24: [E 0; −E·r× E].
    fn x6(x: &Transform) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&x.e);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&x.e);
        m.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(-x.e * skew(&x.r)));
        m
    }

    fn sample() -> (Transform, Inertia, Motion, Force) {
        let pose = Isometry3::from_parts(
            Translation3::new(0.3, -0.2, 0.7),
            UnitQuaternion::from_euler_angles(0.4, -1.1, 2.3),
        );
        let inertia = Matrix3::new(3e-3, 2e-4, -1e-4, 2e-4, 5e-3, 3e-4, -1e-4, 3e-4, 4e-3);
        let i = Inertia::rigid(1.3, &Vector3::new(0.1, 0.05, -0.02), &inertia);
        let m = Motion::new(Vector3::new(1.0, -2.0, 0.5), Vector3::new(0.3, 0.1, -0.7));
        let f = Force::new(Vector3::new(-0.4, 0.9, 1.5), Vector3::new(2.0, -1.0, 0.2));
        (Transform::from_pose(&pose), i, m, f)
    }

    fn close(a: &Matrix6<f64>, b: &Matrix6<f64>) -> bool {
        (a - b).abs().max() <= 1e-13 * b.abs().max().max(1.0)
    }

    #[test]
    fn the_block_formulas_equal_the_dense_6x6_products() {
        let (x, i, m, f) = sample();
        let (xd, id) = (x6(&x), m6(&i));
        let mv = Vector6::new(m.ang.x, m.ang.y, m.ang.z, m.lin.x, m.lin.y, m.lin.z);
        let fv = Vector6::new(f.ang.x, f.ang.y, f.ang.z, f.lin.x, f.lin.y, f.lin.z);
        let xm = x.apply_motion(&m);
        let dense = xd * mv;
        assert!(
            (Vector6::new(xm.ang.x, xm.ang.y, xm.ang.z, xm.lin.x, xm.lin.y, xm.lin.z) - dense)
                .norm()
                < 1e-14
        );
        // X* = X⁻ᵀ; Xᵀ·f for the inverse force map.
        let xf = x.apply_force(&f);
        let dense = xd.try_inverse().unwrap().transpose() * fv;
        assert!(
            (Vector6::new(xf.ang.x, xf.ang.y, xf.ang.z, xf.lin.x, xf.lin.y, xf.lin.z) - dense)
                .norm()
                < 1e-13
        );
        let xtf = x.inv_apply_force(&f);
        let dense = xd.transpose() * fv;
        assert!(
            (Vector6::new(xtf.ang.x, xtf.ang.y, xtf.ang.z, xtf.lin.x, xtf.lin.y, xtf.lin.z)
                - dense)
                .norm()
                < 1e-13
        );
        let xim = x.inv_apply_motion(&m);
        let dense = xd.try_inverse().unwrap() * mv;
        assert!(
            (Vector6::new(xim.ang.x, xim.ang.y, xim.ang.z, xim.lin.x, xim.lin.y, xim.lin.z)
                - dense)
                .norm()
                < 1e-13
        );
        assert!(close(
            &m6(&x.inertia_to_parent(&i)),
            &(xd.transpose() * id * xd)
        ));
        let u = i.mul_motion(&m);
        let uv = Vector6::new(u.ang.x, u.ang.y, u.ang.z, u.lin.x, u.lin.y, u.lin.z);
        assert!((uv - id * mv).norm() < 1e-14);
        assert!(close(
            &m6(&i.minus_rank_one(&u, 2.5)),
            &(id - uv * uv.transpose() / 2.5)
        ));
    }

    #[test]
    fn the_entrywise_rigid_inertia_and_rotation_equal_the_matrix_forms() {
        let (x, _, _, _) = sample();
        let c = Vector3::new(0.1, 0.05, -0.02);
        let ic = Matrix3::new(3e-3, 2e-4, -1e-4, 2e-4, 5e-3, 3e-4, -1e-4, 3e-4, 4e-3);
        let (a, b) = (
            Inertia::rigid(1.3, &c, &ic),
            Inertia::rigid_symmetric(1.3, &c, &ic),
        );
        assert!(close(&m6(&a), &m6(&b)));
        let r = rotate_symmetric(&x.e, &ic);
        assert!((r - x.e.transpose() * ic * x.e).abs().max() <= 1e-18);
        assert_eq!(r, r.transpose(), "exactly symmetric");
    }

    #[test]
    fn the_rigid_inertia_gives_the_kinetic_energy_of_the_body() {
        // ½·vᵀ·I·v against ½·m·|v_c|² + ½·ωᵀ·I_c·ω with v_c = v + ω × c.
        let (_, _, m, _) = sample();
        let c = Vector3::new(0.1, 0.05, -0.02);
        let ic = Matrix3::new(3e-3, 2e-4, -1e-4, 2e-4, 5e-3, 3e-4, -1e-4, 3e-4, 4e-3);
        let i = Inertia::rigid(1.3, &c, &ic);
        let t = 0.5 * m.dot(&i.mul_motion(&m));
        let vc = m.lin + m.ang.cross(&c);
        let expected = 0.5 * 1.3 * vc.norm_squared() + 0.5 * m.ang.dot(&(ic * m.ang));
        assert!((t - expected).abs() < 1e-14 * expected, "{t} vs {expected}");
    }

    #[test]
    fn cross_products_match_their_matrices() {
        // crm(v) = [ω× 0; v× ω×], crf(v) = −crm(v)ᵀ (eqs. 2.31, 2.32).
        let (_, _, m, f) = sample();
        let w = Motion::new(Vector3::new(0.2, 0.7, -0.3), Vector3::new(-1.0, 0.4, 0.8));
        let mut crm = Matrix6::zeros();
        crm.fixed_view_mut::<3, 3>(0, 0).copy_from(&skew(&w.ang));
        crm.fixed_view_mut::<3, 3>(3, 3).copy_from(&skew(&w.ang));
        crm.fixed_view_mut::<3, 3>(3, 0).copy_from(&skew(&w.lin));
        let mv = Vector6::new(m.ang.x, m.ang.y, m.ang.z, m.lin.x, m.lin.y, m.lin.z);
        let fv = Vector6::new(f.ang.x, f.ang.y, f.ang.z, f.lin.x, f.lin.y, f.lin.z);
        let a = w.cross_motion(&m);
        let b = crm * mv;
        assert!(
            (Vector6::new(a.ang.x, a.ang.y, a.ang.z, a.lin.x, a.lin.y, a.lin.z) - b).norm() < 1e-15
        );
        let a = w.cross_force(&f);
        let b = -crm.transpose() * fv;
        assert!(
            (Vector6::new(a.ang.x, a.ang.y, a.ang.z, a.lin.x, a.lin.y, a.lin.z) - b).norm() < 1e-15
        );
    }
}
