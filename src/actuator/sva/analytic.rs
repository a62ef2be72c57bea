//! Closed-form results of the linear SVA model of the thesis (Wiltsie 2010, section 2,
//! eqs. 10–21): transfer functions, steady state, efficiency, shorted
//! output impedance, and the exact solution of the state equations for a constant input.
//!
//! All quantities are SI: volts, rad/s, N·m, N·m·s/rad, kg·m², seconds.
//!
//! The thesis model neglects the motor inductance (eq. 6), so `drive.inductance_h` is not
//! used here, and it is linear, so the supply limit (`MotorGearbox::saturate`) is not
//! applied either: callers that want it saturate `vin_v` before calling.

use nalgebra::{Complex, Matrix2, Vector2};

use super::params::{BenchLoad, SvaParams};

/// Complex numbers in double precision (`num_complex::Complex<f64>`, as re-exported by nalgebra).
pub type Complex64 = Complex<f64>;

/// N = B1·B2 + (B1 + B2)·Beff, the constant term of D(s) (eqs. 10–16), N·m²·s²/rad².
fn dc_denominator(p: &SvaParams, load: &BenchLoad) -> f64 {
    let b1 = p.b1_nms_per_rad;
    let b2 = load.b2_nms_per_rad;
    b1 * b2 + (b1 + b2) * p.drive.beff_nms_per_rad()
}

/// D(s) = s²·Jd·Jl + s·(Jl·(B1 + Beff) + Jd·(B1 + B2)) + B1·B2 + (B1 + B2)·Beff, the common
/// denominator of the transfer functions from Vin (thesis eqs. 10–12).
///
/// Its roots are the eigenvalues of the state matrix of eq. 8 (D(s) = Jd·Jl·det(sI − A)).
pub fn denominator(p: &SvaParams, load: &BenchLoad, s: Complex64) -> Complex64 {
    let jd = p.drive.jd_kgm2();
    let jl = load.jl_kgm2;
    let b1 = p.b1_nms_per_rad;
    let b2 = load.b2_nms_per_rad;
    let beff = p.drive.beff_nms_per_rad();
    s * s * (jd * jl) + s * (jl * (b1 + beff) + jd * (b1 + b2)) + dc_denominator(p, load)
}

/// ω1/Vin = (B1 + B2 + s·Jl)·(g·KT/R) / D(s), gearbox-output speed per input volt,
/// (rad/s)/V (thesis eq. 10).
pub fn transfer_omega1(p: &SvaParams, load: &BenchLoad, s: Complex64) -> Complex64 {
    let num = (s * load.jl_kgm2 + (p.b1_nms_per_rad + load.b2_nms_per_rad))
        * p.drive.torque_per_volt_nm_per_v();
    num / denominator(p, load, s)
}

/// ω2/Vin = B1·(g·KT/R) / D(s), load (SVA output) speed per input volt, (rad/s)/V
/// (thesis eq. 11).
pub fn transfer_omega2(p: &SvaParams, load: &BenchLoad, s: Complex64) -> Complex64 {
    let num = p.b1_nms_per_rad * p.drive.torque_per_volt_nm_per_v();
    Complex64::new(num, 0.0) / denominator(p, load, s)
}

/// τ/Vin = (B2 + s·Jl)·B1·(g·KT/R) / D(s), torque through the series damper per input volt,
/// N·m/V (thesis eq. 12).
pub fn transfer_tau(p: &SvaParams, load: &BenchLoad, s: Complex64) -> Complex64 {
    let num = (s * load.jl_kgm2 + load.b2_nms_per_rad)
        * (p.b1_nms_per_rad * p.drive.torque_per_volt_nm_per_v());
    num / denominator(p, load, s)
}

/// The state the SVA on the bench settles to under a constant input voltage
/// (thesis eqs. 13–16).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyState {
    /// ω1(∞), gearbox output (damper casing) speed, rad/s (eq. 14).
    pub omega1_rad_s: f64,
    /// ω2(∞), load (damper rotor, SVA output) speed, rad/s (eq. 15).
    pub omega2_rad_s: f64,
    /// τ(∞) = B1·(ω1 − ω2), torque through the series damper, N·m (eq. 16).
    pub tau_nm: f64,
}

/// Final values for a step of `vin_v` volts, by the final value theorem on eqs. 10–12
/// (thesis eqs. 13–16), with N = B1·B2 + (B1 + B2)·Beff:
/// ω1 = (B1 + B2)·(g·KT/R)·Vin/N, ω2 = B1·(g·KT/R)·Vin/N, τ = B1·B2·(g·KT/R)·Vin/N.
///
/// N = 0 (no back-EMF damping and no load damper) has no steady state: the speeds then grow
/// without bound, and the result is not finite.
pub fn steady_state(p: &SvaParams, load: &BenchLoad, vin_v: f64) -> SteadyState {
    let b1 = p.b1_nms_per_rad;
    let b2 = load.b2_nms_per_rad;
    let drive = p.drive.torque_per_volt_nm_per_v() * vin_v / dc_denominator(p, load);
    SteadyState {
        omega1_rad_s: (b1 + b2) * drive,
        omega2_rad_s: b1 * drive,
        tau_nm: b1 * b2 * drive,
    }
}

/// η = ω2/ω1 at steady state = B1/(B1 + B2), the power efficiency of the SVA against the
/// bare geared motor (thesis eq. 17). Dimensionless; the damper units cancel, so any
/// consistent unit works for `b1` and `b2`.
///
/// It does not depend on the motor: the same torque crosses the damper, so the power ratio
/// τ·ω2/(τ·ω1) is the speed ratio, and eq. 14 over eq. 15 leaves only the dampers.
pub fn efficiency(b1: f64, b2: f64) -> f64 {
    b1 / (b1 + b2)
}

/// Z_SVA(s) = (s·B1·Jd + B1·Beff)/(s·Jd + B1 + Beff), the output impedance (torque over
/// output speed, N·m·s/rad) that the environment feels when it back-drives the SVA with the
/// motor terminals shorted (Vin = 0) (thesis eq. 21, from eqs. 18–20).
///
/// Limits: Z(0) = B1·Beff/(B1 + Beff), see [`impedance_shorted_dc`]; Z(s → ∞) = B1, because
/// at high frequency the drive inertia Jd holds the damper casing still. In between |Z(jω)|
/// rises monotonically from Z(0) to B1, so the patient never feels more than the damper.
pub fn impedance_shorted(p: &SvaParams, s: Complex64) -> Complex64 {
    let jd = p.drive.jd_kgm2();
    let b1 = p.b1_nms_per_rad;
    let beff = p.drive.beff_nms_per_rad();
    (s * (b1 * jd) + b1 * beff) / (s * jd + (b1 + beff))
}

/// Z_SVA(0) = B1·Beff/(B1 + Beff), N·m·s/rad: the steady shorted impedance, the damper in
/// series with the back-EMF damping (thesis eq. 21 at s = 0).
///
/// Beff → 0 (open circuit) gives 0: the linear model then has no steady impedance and only
/// unmodelled friction remains (thesis section 5).
pub fn impedance_shorted_dc(p: &SvaParams) -> f64 {
    let b1 = p.b1_nms_per_rad;
    let beff = p.drive.beff_nms_per_rad();
    b1 * beff / (b1 + beff)
}

/// The state-space model of the SVA on the bench (thesis eq. 8), x = [ω1, ω2]ᵀ in rad/s,
/// u = Vin in volts:
///
/// ```text
/// A = [ −(B1+Beff)/Jd    B1/Jd       ]   B = [ g·KT/(Jd·R) ]
///     [  B1/Jl          −(B1+B2)/Jl  ]       [ 0           ]
/// ```
///
/// Returns (A in 1/s, B in (rad/s²)/V).
pub fn state_space(p: &SvaParams, load: &BenchLoad) -> (Matrix2<f64>, Vector2<f64>) {
    let jd = p.drive.jd_kgm2();
    let jl = load.jl_kgm2;
    let b1 = p.b1_nms_per_rad;
    let b2 = load.b2_nms_per_rad;
    let beff = p.drive.beff_nms_per_rad();
    let a = Matrix2::new(-(b1 + beff) / jd, b1 / jd, b1 / jl, -(b1 + b2) / jl);
    let b = Vector2::new(p.drive.torque_per_volt_nm_per_v() / jd, 0.0);
    (a, b)
}

/// τ = [B1  −B1]·x = B1·(ω1 − ω2), the torque through the series damper, N·m (thesis
/// eq. 9), from the state x = [ω1, ω2]ᵀ in rad/s and B1 in N·m·s/rad.
pub fn tau_from_state(b1: f64, x: Vector2<f64>) -> f64 {
    b1 * (x[0] - x[1])
}

/// The exact solution of the state equations of eq. 8, ẋ = A·x + B·u, for a constant input
/// `vin_v` held for `t_s` seconds from the state `x0` = [ω1, ω2]ᵀ (rad/s):
/// x(t) = e^{At}·x0 + (∫₀ᵗ e^{Aτ} dτ)·B·u, where the integral equals A⁻¹(e^{At} − I) when A
/// is invertible.
///
/// Exact for any step length (zero-order hold on Vin), so a simulator can take large steps
/// with it. Computed in closed form for the 2×2 case (no series matrix exponential), and it
/// stays finite for a singular A (open circuit with no load damper).
pub fn exact_response(
    p: &SvaParams,
    load: &BenchLoad,
    x0: Vector2<f64>,
    vin_v: f64,
    t_s: f64,
) -> Vector2<f64> {
    let (a, b) = state_space(p, load);
    let (exp_at, integral) = propagator(&a, t_s);
    exp_at * x0 + integral * (b * vin_v)
}

/// e^{At} and Φ(t) = ∫₀ᵗ e^{Aτ} dτ for a real 2×2 matrix A, in closed form.
///
/// By Cayley–Hamilton both are a0·I + a1·A and b0·I + b1·A. With s = tr/2 and
/// q² = s² − det (eigenvalues s ± q), Putzer / Sylvester give
/// a1 = e^{st}·sinh(qt)/q and a0 = e^{st}·cosh(qt) − s·a1; these are entire functions of
/// q², so the repeated (q → 0) and complex (q² < 0) cases are the same formula. From
/// A·Φ = e^{At} − I follow b0 = a1 − tr·b1 and, for det ≠ 0, b1 = (1 − a0)/det.
fn propagator(a: &Matrix2<f64>, t: f64) -> (Matrix2<f64>, Matrix2<f64>) {
    let tr = a[(0, 0)] + a[(1, 1)];
    let det = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)];
    let s = 0.5 * tr;
    // From the entries rather than s² − det: for the SVA the off-diagonal product is
    // positive, so this sum has no cancellation.
    let half_diff = 0.5 * (a[(0, 0)] - a[(1, 1)]);
    let q2 = half_diff * half_diff + a[(0, 1)] * a[(1, 0)];
    let z = q2 * t * t;

    let (a0, a1) = if z.abs() < 1.0 {
        // Taylor series in z: cosh(qt) = Σ zᵏ/(2k)!, sinh(qt)/q = t·Σ zᵏ/(2k+1)!. Covers
        // the repeated-eigenvalue limit without dividing by q.
        let (mut cosh_qt, mut sinhc_qt) = (0.0, 0.0);
        let mut term = 1.0; // zᵏ/(2k)!
        for k in 0..30 {
            cosh_qt += term;
            let odd = term / (2 * k + 1) as f64; // zᵏ/(2k+1)!
            sinhc_qt += odd;
            term = odd * z / (2 * k + 2) as f64;
            if odd.abs() <= 1e-18 * sinhc_qt.abs() {
                break;
            }
        }
        let est = (s * t).exp();
        let a1 = est * t * sinhc_qt;
        (est * cosh_qt - s * a1, a1)
    } else if z > 0.0 {
        // Real distinct eigenvalues. Exponentiate each one rather than multiply e^{st} by
        // cosh(qt): for long steps the product would be 0·∞.
        let q = q2.sqrt();
        let (lp, lm) = real_eigenvalues(s, q, det);
        let (ep, em) = ((lp * t).exp(), (lm * t).exp());
        // qt ≥ 1 here, so e^{λ−t}/e^{λ+t} ≤ e⁻² and the difference does not cancel.
        let a1 = (ep - em) / (2.0 * q);
        let a0 = (lp * em - lm * ep) / (2.0 * q);
        (a0, a1)
    } else {
        // Complex pair s ± iω: cosh(qt) = cos(ωt), sinh(qt)/q = sin(ωt)/ω.
        let w = (-q2).sqrt();
        let est = (s * t).exp();
        let a1 = est * (w * t).sin() / w;
        (est * (w * t).cos() - s * a1, a1)
    };

    let rho = if q2 >= 0.0 {
        s.abs() + q2.sqrt()
    } else {
        det.sqrt()
    };
    let b1 = if det.abs() * t * t >= 1.0 {
        // 1 − a0 ≈ det·t²/2 for short steps; with |det|·t² ≥ 1 the division loses nothing.
        (1.0 - a0) / det
    } else if rho * t <= 2.0 {
        // Short step relative to every time constant: b1 = Σ h_m·t^{m+2}/(m+2)!, with h_m
        // the complete symmetric polynomials of the eigenvalues (h_m = tr·h_{m−1} −
        // det·h_{m−2}); |h_m| ≤ (m+1)·ρᵐ, so 40 terms are far past convergence.
        let (mut h_prev, mut h) = (0.0, 1.0);
        let mut pow_fact = 0.5 * t * t; // t^{m+2}/(m+2)!
        let mut sum = 0.0;
        for m in 0..40 {
            sum += h * pow_fact;
            let h_next = tr * h - det * h_prev;
            h_prev = h;
            h = h_next;
            pow_fact *= t / (m + 3) as f64;
        }
        sum
    } else {
        // Stiff and near-singular: |λ−·λ+|·t² < 1 with ρ·t > 2 forces real eigenvalues, one
        // fast and one slow, far apart. Then b1 is the divided difference of
        // g(λ) = (e^{λt} − 1)/λ, which does not cancel for well-separated nodes.
        let q = q2.sqrt();
        let (lp, lm) = real_eigenvalues(s, q, det);
        let g = |l: f64| {
            if l == 0.0 {
                t
            } else {
                (l * t).exp_m1() / l
            }
        };
        (g(lp) - g(lm)) / (2.0 * q)
    };
    let b0 = a1 - tr * b1;

    let id = Matrix2::identity();
    (id * a0 + a * a1, id * b0 + a * b1)
}

/// The eigenvalues (s + q, s − q), q ≥ 0, each to full relative precision: the one where s
/// and ±q cancel is recovered from the product det.
fn real_eigenvalues(s: f64, q: f64, det: f64) -> (f64, f64) {
    if s < 0.0 {
        let lm = s - q;
        let lp = if lm != 0.0 { det / lm } else { 0.0 };
        (lp, lm)
    } else {
        let lp = s + q;
        let lm = if lp != 0.0 { det / lp } else { 0.0 };
        (lp, lm)
    }
}

#[cfg(test)]
mod tests {
    use super::super::params::MotorGearbox;
    use super::*;
    use nalgebra::Matrix4;

    /// Table 3 of the thesis (least-squares damper fits), converted from mN·m·s/rad to SI.
    const B1H: f64 = 4.73e-3;
    const B1M: f64 = 3.14e-3;
    const B1L: f64 = 1.10e-3;
    const B2H: f64 = 5.40e-3;
    const B2M: f64 = 3.11e-3;
    const B2L: f64 = 1.01e-3;

    /// The thesis default drive: Table 1 values plus the sheet's inertias.
    fn drive(resistance_ohm: f64) -> MotorGearbox {
        MotorGearbox {
            gear_ratio: 837.0 / 13.0,
            torque_constant_nm_per_a: 0.049,
            resistance_ohm,
            inductance_h: 0.0,
            rotor_inertia_kgm2: 4.3e-7,
            gearbox_inertia_kgm2: 1.24e-4,
            supply_voltage_v: None,
            current_limit_a: None,
            gearbox_efficiency: 1.0,
        }
    }

    fn sva(b1: f64, resistance_ohm: f64) -> SvaParams {
        SvaParams {
            drive: drive(resistance_ohm),
            b1_nms_per_rad: b1,
            friction: super::super::params::DriveFriction::NONE,
        }
    }

    fn bench(b2: f64) -> BenchLoad {
        BenchLoad {
            jl_kgm2: 1e-4,
            b2_nms_per_rad: b2,
        }
    }

    fn defaults() -> (SvaParams, BenchLoad) {
        (sva(B1H, 120.0), bench(B2H))
    }

    fn c(re: f64) -> Complex64 {
        Complex64::new(re, 0.0)
    }

    fn jw(w: f64) -> Complex64 {
        Complex64::new(0.0, w)
    }

    fn assert_close(got: f64, want: f64, rel: f64, what: &str) {
        let tol = rel * want.abs().max(1e-300);
        assert!(
            (got - want).abs() <= tol,
            "{what}: got {got:e}, want {want:e}, |diff| {:e} > {tol:e}",
            (got - want).abs()
        );
    }

    fn assert_close_c(got: Complex64, want: Complex64, rel: f64, what: &str) {
        let tol = rel * want.norm();
        assert!(
            (got - want).norm() <= tol,
            "{what}: got {got}, want {want}, |diff| {:e} > {tol:e}",
            (got - want).norm()
        );
    }

    fn assert_vec_close(got: Vector2<f64>, want: Vector2<f64>, tol: f64, what: &str) {
        assert!(
            (got - want).norm() <= tol,
            "{what}: got {got:?}, want {want:?}, |diff| {:e} > {tol:e}",
            (got - want).norm()
        );
    }

    // Test 1 — Table 5 of the thesis, printed to three decimals.
    #[test]
    fn efficiency_reproduces_table_5() {
        let b1s = [("B1H", B1H), ("B1M", B1M), ("B1L", B1L)];
        let b2s = [("B2H", B2H), ("B2M", B2M), ("B2L", B2L)];
        let printed = [
            [0.467, 0.603, 0.824],
            [0.368, 0.502, 0.757],
            [0.169, 0.261, 0.521],
        ];
        for (i, (n1, b1)) in b1s.iter().enumerate() {
            for (j, (n2, b2)) in b2s.iter().enumerate() {
                let eta = efficiency(*b1, *b2);
                println!(
                    "Table 5 {n1}/{n2}: eq. 17 gives {eta:.5}, printed {:.3}",
                    printed[i][j]
                );
                assert!(
                    (eta - printed[i][j]).abs() <= 0.001,
                    "{n1}/{n2}: eq. 17 gives {eta:.5}, Table 5 prints {}",
                    printed[i][j]
                );
            }
        }
    }

    // Eq. 17 is also ω2/ω1 of the full steady state, whatever the motor.
    #[test]
    fn efficiency_is_steady_speed_ratio() {
        for r in [1.0, 12.0, 120.0] {
            let (p, load) = (sva(B1M, r), bench(B2L));
            let ss = steady_state(&p, &load, 5.0);
            assert_close(
                efficiency(B1M, B2L),
                ss.omega2_rad_s / ss.omega1_rad_s,
                1e-14,
                "eta",
            );
        }
    }

    // Test 2 — steady state by the final value theorem and by A·x + B·u = 0.
    #[test]
    fn steady_state_matches_final_value_and_equilibrium() {
        let (p, load) = defaults();
        let vin = 7.0;
        let ss = steady_state(&p, &load, vin);
        let s0 = c(1e-12);
        let fv1 = transfer_omega1(&p, &load, s0) * vin;
        let fv2 = transfer_omega2(&p, &load, s0) * vin;
        let fvt = transfer_tau(&p, &load, s0) * vin;
        assert_close(ss.omega1_rad_s, fv1.re, 1e-9, "omega1 vs FVT");
        assert_close(ss.omega2_rad_s, fv2.re, 1e-9, "omega2 vs FVT");
        assert_close(ss.tau_nm, fvt.re, 1e-9, "tau vs FVT");
        assert!(fv1.im.abs() < 1e-9 * fv1.re.abs());

        let (a, b) = state_space(&p, &load);
        let x = a.lu().solve(&(-b * vin)).expect("A is invertible");
        assert_close(ss.omega1_rad_s, x[0], 1e-12, "omega1 vs LU");
        assert_close(ss.omega2_rad_s, x[1], 1e-12, "omega2 vs LU");
        assert_close(ss.tau_nm, B1H * (x[0] - x[1]), 1e-9, "tau vs LU");
        assert_close(ss.tau_nm, tau_from_state(B1H, x), 1e-9, "tau_from_state");
        // The damper torque equals the load damper's torque at rest.
        assert_close(ss.tau_nm, B2H * ss.omega2_rad_s, 1e-12, "tau = B2·ω2");
    }

    /// Reference for the forced response: e^{At} by nalgebra's Padé exponential and the
    /// forcing term by an LU solve of A·y = (e^{At} − I)·B·u.
    fn response_by_nalgebra_exp(
        a: &Matrix2<f64>,
        b: &Vector2<f64>,
        x0: Vector2<f64>,
        u: f64,
        t: f64,
    ) -> Vector2<f64> {
        let e = (a * t).exp();
        let forced = a
            .lu()
            .solve(&((e - Matrix2::identity()) * b * u))
            .expect("A is invertible");
        e * x0 + forced
    }

    fn rk4(
        a: &Matrix2<f64>,
        b: &Vector2<f64>,
        x0: Vector2<f64>,
        u: f64,
        t: f64,
        h: f64,
    ) -> Vector2<f64> {
        let f = |x: Vector2<f64>| a * x + b * u;
        let n = (t / h).round() as usize;
        assert!(
            (n as f64 * h - t).abs() < 1e-12,
            "t must be a multiple of h"
        );
        let mut x = x0;
        for _ in 0..n {
            let k1 = f(x);
            let k2 = f(x + k1 * (0.5 * h));
            let k3 = f(x + k2 * (0.5 * h));
            let k4 = f(x + k3 * h);
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        x
    }

    // Test 3 — exact response against two independent methods.
    #[test]
    fn exact_response_matches_expm_and_rk4() {
        let (p, load) = defaults();
        let (a, b) = state_space(&p, &load);
        let x0 = Vector2::new(3.0, -1.0);
        let vin = 7.0;
        let scale = steady_state(&p, &load, vin).omega1_rad_s.abs() + x0.norm();
        for t in [1e-4, 5e-4, 1e-3, 1e-2, 0.05, 0.2, 1.0] {
            let got = exact_response(&p, &load, x0, vin, t);
            let want = response_by_nalgebra_exp(&a, &b, x0, vin, t);
            assert_vec_close(got, want, 1e-12 * scale, &format!("vs expm at t={t}"));
        }
        for t in [1e-3, 1e-2, 0.05, 0.2] {
            let got = exact_response(&p, &load, x0, vin, t);
            let want = rk4(&a, &b, x0, vin, t, 1e-6);
            assert_vec_close(got, want, 1e-9 * scale, &format!("vs RK4 at t={t}"));
        }
    }

    #[test]
    fn exact_response_limits() {
        let (p, load) = defaults();
        let x0 = Vector2::new(3.0, -1.0);
        let vin = 7.0;
        assert_eq!(exact_response(&p, &load, x0, vin, 0.0), x0);
        let ss = steady_state(&p, &load, vin);
        let x_inf = exact_response(&p, &load, x0, vin, 10.0);
        assert_close(x_inf[0], ss.omega1_rad_s, 1e-12, "omega1(10 s)");
        assert_close(x_inf[1], ss.omega2_rad_s, 1e-12, "omega2(10 s)");
        // Long steps must not overflow into NaN.
        let far = exact_response(&p, &load, x0, vin, 1e5);
        assert_close(far[0], ss.omega1_rad_s, 1e-12, "omega1(1e5 s)");
        // Two half steps equal one full step (zero-order hold is exact).
        let half = exact_response(&p, &load, x0, vin, 0.015);
        let two = exact_response(&p, &load, half, vin, 0.015);
        let one = exact_response(&p, &load, x0, vin, 0.03);
        assert_vec_close(two, one, 1e-12 * ss.omega1_rad_s, "semigroup");
    }

    /// Reference propagator: e^{At} by nalgebra, and Φ(t) = ∫₀ᵗ e^{Aτ}dτ as the top-right
    /// block of exp([[A, I], [0, 0]]·t) (Van Loan), which needs no inverse of A.
    fn reference_propagator(a: &Matrix2<f64>, t: f64) -> (Matrix2<f64>, Matrix2<f64>) {
        let mut m = Matrix4::zeros();
        m.fixed_view_mut::<2, 2>(0, 0).copy_from(a);
        m.fixed_view_mut::<2, 2>(0, 2)
            .copy_from(&Matrix2::identity());
        let big = (m * t).exp();
        ((a * t).exp(), big.fixed_view::<2, 2>(0, 2).into_owned())
    }

    // The branches that physical parameters never reach: complex, repeated, nearly repeated,
    // singular, stiff, unstable.
    #[test]
    fn propagator_all_eigenvalue_cases() {
        let cases: [(&str, Matrix2<f64>); 10] = [
            ("complex", Matrix2::new(-1.0, 5.0, -5.0, -1.0)),
            ("pure rotation", Matrix2::new(0.0, 2.0, -2.0, 0.0)),
            ("jordan", Matrix2::new(-2.0, 1.0, 0.0, -2.0)),
            ("scalar", Matrix2::new(-3.0, 0.0, 0.0, -3.0)),
            ("nearly repeated", Matrix2::new(-2.0, 1.0, 1e-10, -2.0)),
            ("nilpotent", Matrix2::new(0.0, 1.0, 0.0, 0.0)),
            ("zero", Matrix2::zeros()),
            ("singular stiff", Matrix2::new(-1000.0, 1.0, 1.0, -0.001)),
            ("stiff", Matrix2::new(-1000.0, 2.0, 1.0, -0.5)),
            ("unstable", Matrix2::new(0.5, 1.0, 2.0, -0.3)),
        ];
        for (name, a) in cases {
            for t in [0.0, 1e-4, 0.01, 0.1, 0.7, 3.0] {
                let (e, phi) = propagator(&a, t);
                let (e_ref, phi_ref) = reference_propagator(&a, t);
                let tol_e = 1e-12 * (1.0 + e_ref.norm());
                let tol_p = 1e-12 * (t + phi_ref.norm());
                assert!(
                    (e - e_ref).norm() <= tol_e,
                    "{name} t={t}: e^At {e:?} vs {e_ref:?}"
                );
                assert!(
                    (phi - phi_ref).norm() <= tol_p,
                    "{name} t={t}: Phi {phi:?} vs {phi_ref:?}"
                );
            }
        }
    }

    // Open circuit (R → ∞) with no load damper: A is singular; the response must stay
    // finite and conserve the free coasting of the two coupled inertias.
    #[test]
    fn exact_response_singular_open_circuit() {
        let p = sva(B1H, f64::INFINITY);
        let load = bench(0.0);
        let (a, _) = state_space(&p, &load);
        let x0 = Vector2::new(4.0, 0.0);
        let jd = p.drive.jd_kgm2();
        let jl = load.jl_kgm2;
        for t in [1e-3, 0.1, 10.0] {
            let x = exact_response(&p, &load, x0, 7.0, t);
            let want = reference_propagator(&a, t).0 * x0;
            assert_vec_close(x, want, 1e-12 * x0.norm(), "open circuit");
            // Angular momentum Jd·ω1 + Jl·ω2 is conserved with no external torque.
            assert_close(jd * x[0] + jl * x[1], jd * x0[0], 1e-12, "momentum");
        }
    }

    // Test 4 — transfer functions against (jωI − A)⁻¹·B from the state space.
    #[test]
    fn transfer_functions_match_state_space() {
        for (b1, b2, r) in [(B1H, B2H, 120.0), (B1L, B2M, 120.0), (B1M, B2L, 12.0)] {
            let (p, load) = (sva(b1, r), bench(b2));
            let (a, b) = state_space(&p, &load);
            let ac = a.map(c);
            let bc = b.map(c);
            for w in [0.0, 0.1, 1.0, 10.0, 47.0, 100.0, 1e3, 1e5] {
                let s = jw(w);
                let m = Matrix2::identity().map(c) * s - ac;
                let x = m.lu().solve(&bc).expect("s is not an eigenvalue");
                let g1 = transfer_omega1(&p, &load, s);
                let g2 = transfer_omega2(&p, &load, s);
                let gt = transfer_tau(&p, &load, s);
                assert_close_c(g1, x[0], 1e-12, &format!("w1/Vin at w={w}"));
                assert_close_c(g2, x[1], 1e-12, &format!("w2/Vin at w={w}"));
                assert_close_c(gt, (x[0] - x[1]) * b1, 1e-10, &format!("tau at w={w}"));
                assert_close_c(gt, (g1 - g2) * b1, 1e-10, &format!("tau=B1(w1-w2) w={w}"));
                // D(s) is Jd·Jl·det(sI − A).
                let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
                let jdjl = p.drive.jd_kgm2() * load.jl_kgm2;
                assert_close_c(denominator(&p, &load, s), det * jdjl, 1e-12, "D(s)");
            }
        }
    }

    // Test 5 — shorted impedance.
    #[test]
    fn impedance_limits_and_bound() {
        for r in [12.0, 120.0] {
            for b1 in [B1H, B1M, B1L] {
                let p = sva(b1, r);
                let g = 837.0 / 13.0;
                let beff = (g * 0.049) * (g * 0.049) / r;
                let z0_want = b1 * beff / (b1 + beff);
                assert_close(impedance_shorted_dc(&p), z0_want, 1e-12, "Z(0) closed form");
                let z0 = impedance_shorted(&p, c(0.0));
                assert_close(z0.re, z0_want, 1e-12, "Z(0) from eq. 21");
                assert_eq!(z0.im, 0.0);

                let z_hi = impedance_shorted(&p, jw(1e7));
                assert_close(z_hi.norm(), b1, 1e-6, "|Z(j·1e7)| -> B1");

                let jd = p.drive.jd_kgm2();
                let mut prev = 0.0;
                for k in -30..=70 {
                    let w = 10f64.powf(k as f64 / 10.0);
                    let s = jw(w);
                    let z = impedance_shorted(&p, s);
                    assert!(z.norm() <= b1, "|Z(j{w})| = {} > B1 = {b1}", z.norm());
                    assert!(z.norm() >= prev, "|Z| not monotone at w={w}");
                    prev = z.norm();
                    // Eq. 19 then eq. 20.
                    let ratio = c(b1) / (s * jd + b1 + beff);
                    let z20 = (c(1.0) - ratio) * b1;
                    assert_close_c(z, z20, 1e-12, &format!("eq. 21 vs eq. 20 at w={w}"));
                }
            }
        }
    }

    // The shorted impedance is also what the state equations give when the load side is
    // driven at ω2 and Vin = 0: solve eq. 18 for ω1 as a phasor.
    #[test]
    fn impedance_from_driven_state_equation() {
        let p = sva(B1M, 120.0);
        let (jd, b1, beff) = (p.drive.jd_kgm2(), B1M, p.drive.beff_nms_per_rad());
        for w in [0.3, 30.0, 3000.0] {
            let s = jw(w);
            // Jd·s·ω1 = −(B1 + Beff)·ω1 + B1·ω2 with ω2 = 1 (first row of eq. 8, Vin = 0).
            let omega1 = c(b1) / (s * jd + (b1 + beff));
            let torque = (c(1.0) - omega1) * b1;
            assert_close_c(impedance_shorted(&p, s), torque, 1e-12, "Z vs eq. 18");
        }
    }

    // Test 6 — the reference sheet's numbers for the steady shorted impedance.
    #[test]
    fn impedance_dc_shortfall_numbers() {
        let shortfall_pct = |b1: f64, r: f64| {
            let z0 = impedance_shorted_dc(&sva(b1, r));
            100.0 * (1.0 - z0 / b1)
        };
        for (name, b1) in [("B1H", B1H), ("B1M", B1M), ("B1L", B1L)] {
            for r in [120.0, 12.0] {
                let p = sva(b1, r);
                println!(
                    "R = {r} ohm, Beff = {:.6} N·m·s/rad, {name}: Z(0) = {:.6e}, {:.3} % below B1",
                    p.drive.beff_nms_per_rad(),
                    impedance_shorted_dc(&p),
                    shortfall_pct(b1, r)
                );
            }
        }
        let beff_120 = sva(B1H, 120.0).drive.beff_nms_per_rad();
        assert!((beff_120 - 0.083).abs() < 0.0005, "Beff(120) = {beff_120}");
        let beff_12 = sva(B1H, 12.0).drive.beff_nms_per_rad();
        assert!((beff_12 - 0.83).abs() < 0.005, "Beff(12) = {beff_12}");
        // "5.4 % below B1H and 1.3 % below B1L" with R = 120 Ω, to the printed digit.
        assert!((shortfall_pct(B1H, 120.0) - 5.4).abs() < 0.05);
        assert!((shortfall_pct(B1L, 120.0) - 1.3).abs() < 0.05);
        // "within 1 %" needs R ≈ 12 Ω, for every damper.
        for b1 in [B1H, B1M, B1L] {
            assert!(shortfall_pct(b1, 12.0) < 1.0);
        }
        // And at R = 120 Ω the claim fails for B1H and B1M.
        assert!(shortfall_pct(B1H, 120.0) > 1.0 && shortfall_pct(B1M, 120.0) > 1.0);
    }

    #[test]
    fn tau_from_state_is_eq_9() {
        let c_row = Vector2::new(B1L, -B1L);
        let x = Vector2::new(2.5, 0.75);
        assert_close(tau_from_state(B1L, x), c_row.dot(&x), 1e-15, "eq. 9");
    }
}
