//! The rehab controllers against each actuator's own model: under `zero_torque` the joint
//! feels the actuator with its motor's damping (back-EMF Beff and viscous drive friction
//! bv) compensated and nothing else, never a negative damping; and the ideal source, a
//! perfect torque source, is perfectly transparent.

use crate::common::{at, root, scratch, write};
use nalgebra::Complex;
use svasim::actuator::{ActuatorKind, ActuatorModel};
use svasim::analysis::compare;
use svasim::analysis::impedance::{self, ImpedanceSetup};
use svasim::control::rehab::ControlLaw;
use svasim::scenario::{self, Scenario};

const KINDS: [ActuatorKind; 4] = [
    ActuatorKind::Ideal,
    ActuatorKind::Stiff,
    ActuatorKind::Sva,
    ActuatorKind::Sea,
];

/// The thesis bench shaft (thesis motor and gearbox) under a `zero_torque` controller,
/// with viscous drive friction, a damper B1 = 0.02 N·m·s/rad and a spring k = 0.5 N·m/rad
/// (c = 0.05), so that every series element settles within the measurement's settle time.
fn bench(name: &str, drive: &str) -> Scenario {
    let dir = scratch(name).keep();
    let text = format!(
        r#"name = "{name}"
robot = "{root}/robots/sva_bench.urdf"
duration_s = 1.0

[integration]
dt_s = 0.0005

[joints.output_shaft]
damping_nms_per_rad = 0.0

[joints.output_shaft.actuator]
type = "sva"
drive = {{ {drive} }}
friction = {{ viscous_nms_per_rad = 0.002 }}
sva = {{ b1_nms_per_rad = 0.02 }}
sea = {{ spring_nm_per_rad = 0.5, spring_damping_nms_per_rad = 0.05 }}

[joints.output_shaft.backdrive]
speed_rad_s = {{ type = "constant", value = 0.0 }}

[controller]
type = "zero_torque"
"#,
        root = root().display()
    );
    scenario::load(&write(&dir, "bench.toml", &text)).unwrap()
}

fn setup(kind: ActuatorKind, shorted: bool) -> ImpedanceSetup {
    ImpedanceSetup {
        joint: 0,
        actuators: vec![kind],
        amplitude_rad_s: 1.0,
        shorted,
    }
}

fn model(scn: &Scenario, kind: ActuatorKind) -> ActuatorModel {
    compare::variant(scn, kind).unwrap().joints[0].actuator
}

/// The impedance the joint feels under τ_d = 0 with the motor's damping compensated
/// exactly, from the linear rotor equations with Beff + bv → 0 (continuous time): the
/// rotor inertia Jd behind the series element ke, ke·s·Jd/(s·Jd + ke) (thesis eq. 21 with
/// Beff = 0), the bare reflected inertia s·Jd for the stiff motor, 0 for the ideal source.
fn zero_torque_closed_form(m: &ActuatorModel, s: Complex<f64>) -> Complex<f64> {
    let behind = |jd: f64, ke: Complex<f64>| ke * s * jd / (s * jd + ke);
    match m {
        ActuatorModel::Ideal(_) | ActuatorModel::None => Complex::new(0.0, 0.0),
        ActuatorModel::Stiff(p) => s * p.drive.jd_kgm2(),
        ActuatorModel::Sva(p) => behind(p.drive.jd_kgm2(), Complex::new(p.b1_nms_per_rad, 0.0)),
        ActuatorModel::Sea(p) => behind(
            p.drive.jd_kgm2(),
            Complex::new(p.spring_nm_per_rad, 0.0) / s + p.spring_damping_nms_per_rad,
        ),
    }
}

#[test]
fn zero_torque_impedance_is_the_actuator_without_its_motor_damping() {
    let scn = bench("zt-freq", "gearbox_efficiency = 1.0");
    for kind in KINDS {
        let m = model(&scn, kind);
        for f_hz in [0.5, 2.0, 6.0] {
            let s = Complex::new(0.0, std::f64::consts::TAU * f_hz);
            let z = impedance::measure_frequency(&scn, &setup(kind, false), kind, f_hz).unwrap();
            let z_short =
                impedance::measure_frequency(&scn, &setup(kind, true), kind, f_hz).unwrap();
            let expected = zero_torque_closed_form(&m, s);
            let closed_short = m.impedance_shorted(s);
            println!(
                "{:>5} {f_hz:>4} Hz: zero_torque Z = {z:.5e} (closed form {expected:.5e}); shorted Z = {z_short:.5e} (closed form {closed_short:.5e})",
                kind.name()
            );
            // The controller holds its voltage over each step from the encoder at the
            // step's start, so the compensated damping lags: at a sample the motor's
            // residual torque is (Beff + bv)·(ω(t_k) − ω(t_k + dt)), at most
            // (Beff + bv)·|1 − e^(−s·dt)| ≤ (Beff + bv)·ω·dt per unit speed (2 % of the
            // stiff motor's s·Jd here).
            let d = m.drive().unwrap();
            let bv = match &m {
                ActuatorModel::Stiff(p) => p.friction.viscous_nms_per_rad,
                ActuatorModel::Sva(p) => p.friction.viscous_nms_per_rad,
                ActuatorModel::Sea(p) => p.friction.viscous_nms_per_rad,
                _ => 0.0,
            };
            let held = if kind == ActuatorKind::Ideal {
                0.0
            } else {
                (d.beff_nms_per_rad() + bv) * s.im * scn.dt_s
            };
            let tol = 0.01 * expected.norm() + held + 1e-12;
            assert!(
                (z - expected).norm() <= tol,
                "{} at {f_hz} Hz: zero_torque Z = {z}, closed form {expected}",
                kind.name()
            );
            // Never a negative damping: the joint never gets energy from a zero-torque
            // actuator (Re Z ≥ 0, to the fit's round-off on a pure inertia).
            assert!(
                z.re >= -1e-3 * z.norm() - 1e-12,
                "{} at {f_hz} Hz: Re Z = {} < 0",
                kind.name(),
                z.re
            );
            // Nothing worse than the actuator itself: the stiff motor's s·Jd is below its
            // shorted s·Jd + Beff + bv at every frequency; behind the SVA's damper the
            // patient never feels more than B1 (|ke·x/(x + ke)| ≤ ke for a pure inertia
            // x). Not "below shorted" for the SVA and SEA: above a few hertz the free
            // rotor behind the series element can exceed the damped one (10 % for the
            // SVA here), and the SEA's spring–rotor mode loses the damping Beff gave it.
            let bound = match &m {
                ActuatorModel::Stiff(_) | ActuatorModel::Ideal(_) => Some(closed_short.norm()),
                ActuatorModel::Sva(p) => Some(p.b1_nms_per_rad),
                _ => None,
            };
            if let Some(b) = bound {
                assert!(
                    z.norm() <= 1.01 * b + held + 1e-12,
                    "{} at {f_hz} Hz: |Z| = {} above {b}",
                    kind.name(),
                    z.norm()
                );
            }
            // The shorted measurement agrees with the shorted closed form, so the two
            // regimes are measured alike.
            assert!(
                (z_short - closed_short).norm() <= 0.02 * closed_short.norm() + 1e-12,
                "{} at {f_hz} Hz: shorted Z = {z_short}, closed form {closed_short}",
                kind.name()
            );
        }
    }
}

#[test]
fn zero_torque_leaves_no_steady_drag_and_never_pushes() {
    // Steady back-driving speed: the shorted drive drags with Beff + bv behind its series
    // element; under zero_torque the motor's damping, viscous friction and (with a lossy
    // gearbox, η = 0.8, and with an inductance) its efficiency are compensated from the
    // model, so the steady impedance is zero — not negative (the old law put +Beff·ω2 on
    // the ideal source, a negative damping −Beff).
    for (name, drive) in [
        ("zt-dc-lossless", "gearbox_efficiency = 1.0"),
        (
            "zt-dc-lossy",
            "gearbox_efficiency = 0.8, inductance_h = 0.002",
        ),
    ] {
        let scn = bench(name, drive);
        for kind in KINDS {
            let m = model(&scn, kind);
            let d = m.drive().unwrap();
            // The DC limit (the SEA's k/s is singular at s = 0 itself).
            let shorted_dc = m.impedance_shorted(Complex::new(0.0, 1e-9)).re;
            for w in [-2.0, 0.5, 2.0] {
                let z = impedance::measure_speed(&scn, &setup(kind, false), kind, w).unwrap();
                let z_short = impedance::measure_speed(&scn, &setup(kind, true), kind, w).unwrap();
                println!(
                    "{name:>15} {:>5} at {w:>4} rad/s: zero_torque Z = {z:.3e}, shorted Z = {z_short:.4e} (lossless closed form {shorted_dc:.4e}; Beff = {:.4e})",
                    kind.name(),
                    d.beff_nms_per_rad()
                );
                assert!(
                    z.abs() <= 1e-3 * d.beff_nms_per_rad(),
                    "{name} {} at {w} rad/s: zero_torque Z = {z}",
                    kind.name()
                );
                if kind != ActuatorKind::Ideal {
                    assert!(
                        z_short > 0.5 * shorted_dc,
                        "{name} {} at {w} rad/s: shorted Z = {z_short}",
                        kind.name()
                    );
                }
            }
        }
    }
}

/// Peak |F| over every cuff of a variant, N.
fn peak_cuff_force_n(v: &compare::Variant) -> f64 {
    v.safety()
        .cuffs
        .iter()
        .map(|c| c.peak_force_n)
        .fold(0.0, f64::max)
}

#[test]
fn the_ideal_source_is_the_most_transparent_and_passes() {
    // Both scenarios under zero_torque (transparency as shipped; spasm_elbow's impedance
    // controller switched to zero_torque): a perfect torque source commanded zero torque
    // adds nothing to the patient's arm, so every other actuator can only add force.
    for rel in ["scenarios/transparency.toml", "scenarios/spasm_elbow.toml"] {
        let mut scn = scenario::load(&at(rel)).unwrap();
        scn.controller.as_mut().unwrap().law = ControlLaw::ZeroTorque;
        let variants = compare::run(&scn, &KINDS).unwrap();
        for v in &variants {
            println!(
                "{rel} under zero_torque {:>5}: peak cuff force {:.3} N, {}",
                v.kind.name(),
                peak_cuff_force_n(v),
                if v.safety().pass() { "PASS" } else { "FAIL" }
            );
        }
        let ideal = variants
            .iter()
            .find(|v| v.kind == ActuatorKind::Ideal)
            .unwrap();
        assert!(
            ideal.safety().pass(),
            "{rel}: ideal fails: {:?}",
            ideal.safety().first()
        );
        for v in variants.iter().filter(|v| v.kind != ActuatorKind::Ideal) {
            assert!(
                peak_cuff_force_n(ideal) < peak_cuff_force_n(v),
                "{rel}: ideal peak cuff force {} N is not below {}'s {} N",
                peak_cuff_force_n(ideal),
                v.kind.name(),
                peak_cuff_force_n(v)
            );
        }
    }
}

#[test]
fn the_impedance_measurement_runs_the_robot_controller() {
    // An ideal torque source under an impedance law τ = K·(q_ref − q) + D·(q̇_ref − q̇) with
    // a constant reference: back-driven at ω2 = A·sin(2πft) the joint feels
    // Z(jω) = −τ/ω2 = D + K/(jω), the law itself, delayed by the one-period hold of the
    // controller's voltage. Before the measurement ran the controller, it read Z = 0.
    let dir = crate::common::scratch("impedance-controller");
    let text = format!(
        r#"robot = "{}/robots/sva_bench.urdf"
duration_s = 1.0
[integration]
dt_s = 0.0002
[joints.output_shaft]
damping_nms_per_rad = 0.0
[joints.output_shaft.actuator]
type = "ideal"
[controller]
type = "impedance"
[controller.joints.output_shaft]
stiffness_nm_per_rad = 0.05
damping_nms_per_rad = 0.004
"#,
        crate::common::root().display()
    );
    let path = crate::common::write(&dir, "impedance_controller.toml", &text);
    let scn = scenario::load(&path).unwrap();
    let setup = svasim::analysis::impedance::ImpedanceSetup {
        joint: 0,
        actuators: vec![ActuatorKind::Ideal],
        amplitude_rad_s: 0.5,
        shorted: false,
    };
    let (k, d) = (0.05, 0.004);
    for f in [0.5, 2.0, 5.0] {
        let z =
            svasim::analysis::impedance::measure_frequency(&scn, &setup, ActuatorKind::Ideal, f)
                .unwrap();
        let w = std::f64::consts::TAU * f;
        let expected = Complex::new(d, -k / w);
        let rel = (z - expected).norm() / expected.norm();
        println!("{f} Hz: Z = {z:.5}, D + K/(jω) = {expected:.5}, rel. error {rel:.2e}");
        // The hold delays τ by about dt/2: a phase of ω·dt/2 (6e-3 rad at 5 Hz).
        assert!(rel < 1e-2, "{f} Hz: {z} vs {expected}");
    }
    // Shorted, the controller is off and the ideal source is nothing: Z = 0.
    let shorted = svasim::analysis::impedance::ImpedanceSetup {
        shorted: true,
        ..setup
    };
    let z0 =
        svasim::analysis::impedance::measure_frequency(&scn, &shorted, ActuatorKind::Ideal, 2.0)
            .unwrap();
    assert!(z0.norm() < 1e-9, "{z0}");
}
