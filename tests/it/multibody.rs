//! The multibody on its own: a planar two-link arm against an independent integration of
//! its equations of motion (written out here by hand, integrated with RK4), and its energy.

use crate::common::at;
use svasim::model::load_urdf;
use svasim::physics::{DofLoad, EngineKind, Physics};

const G: f64 = 9.81;

/// The arm of robots/two_link_arm.urdf: rods of mass m, length l, com at l/2, inertia i
/// about the com and the joint axis (y).
struct Arm {
    m: f64,
    l: f64,
    i: f64,
}

impl Arm {
    fn shipped() -> Self {
        Arm {
            m: 1.0,
            l: 0.3,
            i: 7.6e-3,
        }
    }

    /// Joint angles are rotations about +y, which turn +x towards −z: a point at distance a
    /// along a link at absolute angle φ sits at (a·cos φ, −a·sin φ).
    fn mass_matrix(&self, q2: f64) -> [[f64; 2]; 2] {
        let (m, l, lc, i) = (self.m, self.l, self.l / 2.0, self.i);
        let c = q2.cos();
        let m11 = m * lc * lc + i + m * (l * l + lc * lc + 2.0 * l * lc * c) + i;
        let m12 = m * (lc * lc + l * lc * c) + i;
        let m22 = m * lc * lc + i;
        [[m11, m12], [m12, m22]]
    }

    fn accel(&self, q: [f64; 2], v: [f64; 2]) -> [f64; 2] {
        let (m, l, lc) = (self.m, self.l, self.l / 2.0);
        let h = m * l * lc * q[1].sin();
        // Velocity-product terms c and gravity terms g of M·q̈ + c + g = 0,
        // from V = −g·[(m·lc + m·l)·sin q1 + m·lc·sin(q1 + q2)].
        let c1 = -h * (2.0 * v[0] * v[1] + v[1] * v[1]);
        let c2 = h * v[0] * v[0];
        let g1 = -G * ((m * lc + m * l) * q[0].cos() + m * lc * (q[0] + q[1]).cos());
        let g2 = -G * m * lc * (q[0] + q[1]).cos();
        let mm = self.mass_matrix(q[1]);
        let r = [-c1 - g1, -c2 - g2];
        let det = mm[0][0] * mm[1][1] - mm[0][1] * mm[1][0];
        [
            (mm[1][1] * r[0] - mm[0][1] * r[1]) / det,
            (mm[0][0] * r[1] - mm[1][0] * r[0]) / det,
        ]
    }

    fn energy(&self, q: [f64; 2], v: [f64; 2]) -> f64 {
        let (m, l, lc) = (self.m, self.l, self.l / 2.0);
        let mm = self.mass_matrix(q[1]);
        let t =
            0.5 * (mm[0][0] * v[0] * v[0] + 2.0 * mm[0][1] * v[0] * v[1] + mm[1][1] * v[1] * v[1]);
        let pot = -G * ((m * lc + m * l) * q[0].sin() + m * lc * (q[0] + q[1]).sin());
        t + pot
    }

    fn rk4(&self, q: [f64; 2], v: [f64; 2], h: f64) -> ([f64; 2], [f64; 2]) {
        let f = |q: [f64; 2], v: [f64; 2]| (v, self.accel(q, v));
        let add = |a: [f64; 2], b: [f64; 2], s: f64| [a[0] + s * b[0], a[1] + s * b[1]];
        let (k1q, k1v) = f(q, v);
        let (k2q, k2v) = f(add(q, k1q, h / 2.0), add(v, k1v, h / 2.0));
        let (k3q, k3v) = f(add(q, k2q, h / 2.0), add(v, k2v, h / 2.0));
        let (k4q, k4v) = f(add(q, k3q, h), add(v, k3v, h));
        let comb = |x: [f64; 2], a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]| {
            [
                x[0] + h / 6.0 * (a[0] + 2.0 * b[0] + 2.0 * c[0] + d[0]),
                x[1] + h / 6.0 * (a[1] + 2.0 * b[1] + 2.0 * c[1] + d[1]),
            ]
        };
        (comb(q, k1q, k2q, k3q, k4q), comb(v, k1v, k2v, k3v, k4v))
    }
}

/// Runs the arm released at rest from `q0` for 2 s at step `dt`, beside RK4 at dt/10.
/// Returns (max |q − q_rk4|, max |E − E0| / peak kinetic energy, peak kinetic energy).
fn release(engine: EngineKind, q0: [f64; 2], dt: f64) -> (f64, f64, f64) {
    let arm = Arm::shipped();
    let model = load_urdf(&at("robots/two_link_arm.urdf")).unwrap();
    let mut ph = Physics::build(engine, &model, [0.0, 0.0, -G], &q0, &[0.0, 0.0]).unwrap();
    let (mut q, mut v) = (q0, [0.0, 0.0]);
    let e0 = arm.energy(q0, v);
    let mut max_q_err: f64 = 0.0;
    let mut max_e_drift: f64 = 0.0;
    // The potential's zero is arbitrary, so energy is measured against the swing's own
    // scale: the largest kinetic energy it reaches.
    let mut peak_kinetic: f64 = 0.0;
    let loads = [DofLoad::default(); 2];
    let n = (2.0 / dt).round() as usize;
    for _ in 0..n {
        ph.step(dt, &loads);
        for _ in 0..10 {
            (q, v) = arm.rk4(q, v, dt / 10.0);
        }
        let qs = [ph.q(0), ph.q(1)];
        let vs = [ph.qd(0), ph.qd(1)];
        max_q_err = max_q_err
            .max((qs[0] - q[0]).abs())
            .max((qs[1] - q[1]).abs());
        max_e_drift = max_e_drift.max((arm.energy(qs, vs) - e0).abs());
        peak_kinetic = peak_kinetic.max(arm.energy(qs, vs) - arm.energy(qs, [0.0, 0.0]));
    }
    // The reference conserves energy itself (a check on the reference).
    assert!(((arm.energy(q, v) - e0) / peak_kinetic).abs() < 1e-8);
    (max_q_err, max_e_drift / peak_kinetic, peak_kinetic)
}

#[test]
fn two_link_arm_conserves_energy_and_matches_an_independent_integration() {
    for engine in crate::common::ENGINES {
        println!("engine: {}", engine.name());
        // Released at rest from 45°/45° below the horizontal, no damping, no actuation.
        let q0 = [std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_4];
        let (err, drift, peak) = release(engine, q0, 1e-4);
        let (err_half, drift_half, _) = release(engine, q0, 5e-5);
        println!(
            "dt 0.1 ms: max |q − q_rk4| = {err:.3e} rad, energy drift {drift:.3e} of the peak kinetic energy {peak:.3} J; \
             dt 0.05 ms: {err_half:.3e} rad, {drift_half:.3e}"
        );
        assert!(drift < 2e-3, "energy drift {drift}");
        // Measured at 0.1 ms: articulated 1.5e-2 rad, rapier 7.1e-3 rad. Both are the
        // symplectic Euler base, first order; the error constants differ by about 2×
        // because the two engines do not evaluate the velocity-product forces the same way
        // within the step.
        assert!(err < 2e-2, "trajectory error {err} rad");
        // The base step is first order: halving dt halves the distance to the reference,
        // so the engine and the reference integrate the same equations of motion.
        let order = (err / err_half).log2();
        assert!((order - 1.0).abs() < 0.15, "observed order {order}");
    }
}
