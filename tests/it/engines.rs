//! The two multibody engines against each other (issue 12, item 4): every shipped scenario
//! on the articulated engine (svasim's ABA) and on rapier3d-f64's multibodies, compared in
//! joint angles, patient joint angles, peak cuff forces and verdicts.
//!
//! The engines share nothing below the run loop's affine loads: different mass-matrix
//! algorithms (ABA vs rapier's dense multibody), different impulse solvers for the stops
//! and the friction. Both take the same base substep, so their trajectories differ by the
//! two integration errors and round-off. The tolerance is therefore built from each run's
//! own accumulated error estimate (the sum of its local estimates, `AccuracyReport`),
//! plus, for each end-stop contact the stepper located, the contact band
//! ([`STOP_CONTACT_BAND`]): a located contact ends anywhere within the band of the stop,
//! and the joint stops dead there, a local position error the tableau does not see. The
//! sum of both runs' local errors is multiplied by 10 (the motion can amplify a local
//! error: a 4-DoF arm swinging for 10 s does), plus a floor of 1e-9 rad for round-off.

use crate::common::at;
use svasim::analysis::outcome::{self, RunOutcome};
use svasim::physics::{EngineKind, STOP_CONTACT_BAND};
use svasim::scenario::{self, Scenario};
use svasim::sim::runner::Logging;
use svasim::sim::sink::RunLog;

/// A run on one engine: its log at 1 ms and its outcome.
fn on(scn: &Scenario, engine: EngineKind) -> (RunLog, RunOutcome) {
    let mut s = scn.clone();
    s.engine = engine;
    // Sweep and drive tables do not matter to a plain run; the reference path of a
    // transparency scenario is the engine's own unassisted run.
    let reference = outcome::reference_hand_path(&s).unwrap();
    outcome::simulate_in_memory(&s, Logging::Every(1), reference.as_deref()).unwrap()
}

/// The run's accumulated local errors, rad: the tableau's estimate and the contact band
/// of every located stop contact.
fn accumulated(o: &RunOutcome) -> f64 {
    o.accuracy.as_ref().map_or(0.0, |a| {
        a.accumulated_rad().unwrap_or(0.0) + a.stop_contacts as f64 * STOP_CONTACT_BAND
    })
}

/// Largest difference over the common samples of `f` (one value per joint and sample).
fn max_diff<T>(a: &[Vec<T>], b: &[Vec<T>], f: impl Fn(&T) -> f64) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (f(p) - f(q)).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn every_shipped_scenario_agrees_on_both_engines_within_their_error_estimates() {
    let mut names: Vec<_> = std::fs::read_dir(at("scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 18, "{names:?}");
    let mut failures = Vec::new();
    for path in &names {
        let scn = scenario::load(path).unwrap();
        let (la, oa) = on(&scn, EngineKind::Articulated);
        let (lr, or) = on(&scn, EngineKind::Rapier);
        let (ea, er) = (accumulated(&oa), accumulated(&or));
        let tol = 10.0 * (ea + er) + 1e-9;
        let q = max_diff(&la.samples, &lr.samples, |s| s.theta2_rad);
        let qp = max_diff(&la.patient, &lr.patient, |s| s.q_rad);
        let peak = |o: &RunOutcome| -> Vec<f64> {
            o.safety
                .as_ref()
                .map(|r| r.cuffs.iter().map(|c| c.peak_force_n).collect())
                .unwrap_or_default()
        };
        let (pa, pr) = (peak(&oa), peak(&or));
        let force = pa
            .iter()
            .zip(&pr)
            .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
            .fold(0.0, f64::max);
        println!(
            "{:<32} steps {:>6}  |Δq| {:.2e} rad, patient {:.2e} rad (tolerance {:.2e}: estimates {:.2e} + {:.2e}); peak cuff force Δ {:.1e} (relative); verdicts {:?} / {:?}",
            scn.name,
            la.samples.len(),
            q,
            qp,
            tol,
            ea,
            er,
            force,
            oa.verdict(),
            or.verdict()
        );
        assert_eq!(la.samples.len(), lr.samples.len(), "{}", scn.name);
        assert!(oa.complete() && or.complete(), "{}", scn.name);
        if q > tol || qp > tol {
            failures.push(format!("{}: |Δq| {q:.2e}, patient {qp:.2e} > {tol:.2e}", scn.name));
        }
        // A cuff force follows from the stretch, i.e. from the same angle differences
        // times the cuff stiffness over the limb lever; 1e-4 of the peak is far above
        // that at these tolerances and far below any safety margin.
        if force > 1e-4 {
            failures.push(format!("{}: peak cuff force differs by {force:.1e}", scn.name));
        }
        if oa.verdict() != or.verdict() {
            failures.push(format!("{}: verdicts differ", scn.name));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
