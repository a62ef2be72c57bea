//! What a run tells its user: simulated steady state beside the thesis's closed form
//! (eqs. 14–17), as a table and as JSON. Pure functions of the scenario and the log.

use crate::actuator::sva::analytic;
use crate::actuator::sva::BenchLoad;
use crate::actuator::ActuatorModel;
use crate::scenario::Scenario;
use crate::sim::runner::{JointSample, RunLog};

/// Steady values of one SVA joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steady {
    /// ω1, rad/s.
    pub omega1_rad_s: f64,
    /// ω2, rad/s.
    pub omega2_rad_s: f64,
    /// τ, N·m.
    pub tau_nm: f64,
}

impl Steady {
    /// ω2/ω1, the efficiency of eq. 17 (NaN when ω1 = 0).
    pub fn ratio(&self) -> f64 {
        self.omega2_rad_s / self.omega1_rad_s
    }
}

/// The simulated end state of one actuated joint beside the closed form, where it applies.
#[derive(Debug, Clone, PartialEq)]
pub struct SteadyComparison {
    /// Joint name.
    pub joint: String,
    /// B1 of its SVA, N·m·s/rad.
    pub b1_nms_per_rad: f64,
    /// Its joint damping (B2 on the bench), N·m·s/rad.
    pub b2_nms_per_rad: f64,
    /// The command's final value, V, if it settles.
    pub vin_v: Option<f64>,
    /// The last simulated sample.
    pub simulated: Steady,
    /// Eqs. 14–16, when the closed form applies: one moving joint (the bench rig: the
    /// load is the link inertia and the joint damping B2, gravity acting on the axis
    /// only) and a command that settles to a constant.
    pub analytic: Option<Steady>,
    /// Whether the run had settled: the last sample differs from the one a tenth of the
    /// run earlier by less than 1e-6 relative.
    pub settled: bool,
    /// Under a speed backdrive: the impedance the environment feels at the end,
    /// −τ/ω2 (N·m·s/rad).
    pub backdrive_impedance_nms_per_rad: Option<f64>,
    /// Eq. 21 at s = 0, B1·Beff/(B1 + Beff) (N·m·s/rad).
    pub z_eq21_dc_nms_per_rad: f64,
}

/// Relative error `(sim − exact)/exact` (absolute when exact = 0).
pub fn rel_error(sim: f64, exact: f64) -> f64 {
    if exact == 0.0 {
        sim
    } else {
        (sim - exact) / exact.abs()
    }
}

fn steady_of(s: &JointSample) -> Steady {
    Steady {
        omega1_rad_s: s.omega1_rad_s,
        omega2_rad_s: s.omega2_rad_s,
        tau_nm: s.tau_nm,
    }
}

/// Compares the end of `log` with eqs. 14–16 for every SVA joint of `scn`.
pub fn steady_comparisons(scn: &Scenario, log: &RunLog) -> Vec<SteadyComparison> {
    let mut out = Vec::new();
    let n = log.times_s.len();
    let Some(t_end) = log.times_s.last().copied() else {
        return out;
    };
    // The sample about a tenth of the run before the end, for the settling check.
    let earlier = log
        .times_s
        .iter()
        .rposition(|&t| t <= t_end - 0.1 * scn.duration_s)
        .filter(|&k| k + 1 < n);
    for (j, js) in scn.joints.iter().enumerate() {
        let ActuatorModel::Sva(p) = js.actuator else {
            continue;
        };
        let last = log.samples[n - 1][j];
        let settled = earlier.is_some_and(|k| {
            let e = log.samples[k][j];
            [
                (last.omega1_rad_s, e.omega1_rad_s),
                (last.omega2_rad_s, e.omega2_rad_s),
                (last.tau_nm, e.tau_nm),
            ]
            .iter()
            .all(|&(a, b)| (a - b).abs() <= 1e-6 * a.abs().max(1e-12))
        });
        let vin = js.command.final_value().map(|v| p.drive.saturate(v));
        // The closed form is the thesis's linear model on the bench rig: one joint, nothing
        // back-driving it, no friction, limits or gearbox loss.
        let linear = p.friction == crate::actuator::motor::DriveFriction::NONE
            && p.drive.gearbox_efficiency == 1.0
            && p.drive.current_limit_a.is_none()
            && js.backdrive == crate::scenario::Backdrive::None;
        let analytic = match vin {
            Some(v) if scn.joints.len() == 1 && linear => {
                let load = BenchLoad {
                    // Jl does not enter the steady state (eqs. 14–16).
                    jl_kgm2: 1.0,
                    b2_nms_per_rad: js.damping_nms_per_rad,
                };
                let s = analytic::steady_state(&p, &load, v);
                Some(Steady {
                    omega1_rad_s: s.omega1_rad_s,
                    omega2_rad_s: s.omega2_rad_s,
                    tau_nm: s.tau_nm,
                })
            }
            _ => None,
        };
        out.push(SteadyComparison {
            joint: js.name.clone(),
            b1_nms_per_rad: p.b1_nms_per_rad,
            b2_nms_per_rad: js.damping_nms_per_rad,
            vin_v: vin,
            simulated: steady_of(&last),
            analytic,
            settled,
            backdrive_impedance_nms_per_rad: match js.backdrive {
                crate::scenario::Backdrive::Speed { .. } if last.omega2_rad_s != 0.0 => {
                    Some(-last.tau_nm / last.omega2_rad_s)
                }
                _ => None,
            },
            z_eq21_dc_nms_per_rad: analytic::impedance_shorted_dc(&p),
        });
    }
    out
}

/// The steady-state table `svasim run` prints.
pub fn steady_table(cmp: &[SteadyComparison]) -> String {
    let mut s = String::new();
    if cmp.is_empty() {
        return "no SVA joints: no steady-state comparison\n".into();
    }
    s.push_str(&format!(
        "{:<14} {:<18} {:>14} {:>14} {:>11}\n",
        "joint", "quantity", "simulated", "eqs. 14-17", "rel. error"
    ));
    for c in cmp {
        let rows: [(&str, f64, Option<f64>); 4] = [
            (
                "omega1 [rad/s]",
                c.simulated.omega1_rad_s,
                c.analytic.map(|a| a.omega1_rad_s),
            ),
            (
                "omega2 [rad/s]",
                c.simulated.omega2_rad_s,
                c.analytic.map(|a| a.omega2_rad_s),
            ),
            (
                "tau [N.m]",
                c.simulated.tau_nm,
                c.analytic.map(|a| a.tau_nm),
            ),
            (
                "omega2/omega1",
                c.simulated.ratio(),
                c.analytic.map(|a| a.ratio()),
            ),
        ];
        for (q, sim, an) in rows {
            let (a, e) = match an {
                Some(a) => (
                    format!("{a:>14.6e}"),
                    format!("{:>+11.2e}", rel_error(sim, a)),
                ),
                None => (format!("{:>14}", "n/a"), format!("{:>11}", "")),
            };
            s.push_str(&format!(
                "{:<14} {:<18} {:>14.6e} {} {}\n",
                c.joint, q, sim, a, e
            ));
        }
        if !c.settled {
            s.push_str(&format!(
                "{:<14} (not settled at the end of the run: lengthen duration_s for a steady state)\n",
                c.joint
            ));
        }
    }
    s
}

/// One console line: each cuff's misalignment at t = 0 after placement.
pub fn registration_line(p: &crate::scenario::patient::PatientSetup) -> String {
    let cuffs: Vec<String> = p
        .registration
        .iter()
        .map(|r| format!("{} {:.2e} m", r.name, r.distance_m))
        .collect();
    format!(
        "registration ({}): cuff point to patient segment at t = 0: {}\n",
        match p.place_patient {
            crate::scenario::patient::PlacePatient::AsGiven => "as given",
            crate::scenario::patient::PlacePatient::Fit => "fitted",
        },
        cuffs.join(", ")
    )
}

/// One line on the run's accuracy, and a warning when the estimate is past the scenario's
/// threshold (or an adaptive step could not meet its tolerance).
pub fn accuracy_lines(
    scn: &Scenario,
    accuracy: Option<&crate::sim::stepping::AccuracyReport>,
) -> (String, Option<String>) {
    let st = &scn.stepping;
    let Some(a) = accuracy else {
        return (
            format!(
                "stepping: {} (order {})",
                st.method.name(),
                st.method.order()
            ),
            None,
        );
    };
    let est = a.accumulated_rad();
    let unit = match st.method {
        crate::sim::stepping::Method::Dopri5 => "right-hand-side evaluations",
        _ => "base substeps",
    };
    // Under dopri5, the steps at an end stop or too stiff for it (extrapolated) are
    // counted apart.
    let own_steps = a.steps.saturating_sub(a.stop_steps + a.stiff_steps);
    let own_work = a
        .base_substeps
        .saturating_sub(a.stop_step_substeps + a.stiff_step_substeps);
    let mut line = format!(
        "stepping: {} (order {}), {:.1} {unit} per step; error estimate: accumulated {} (largest local {:.2e} rad, {} of {} steps estimated)",
        st.method.name(),
        st.method.order(),
        own_work as f64 / own_steps.max(1) as f64,
        est.map_or("not estimated".into(), |e| format!("{e:.2e} rad")),
        a.local_max_rad,
        a.estimated_steps,
        a.steps
    );
    if a.stop_contacts > 0 {
        line += &format!("; end-stop impacts located: {}", a.stop_contacts);
    }
    if a.behaviour_switches > 0 {
        line += &format!(
            "; patient behaviour switches located: {}",
            a.behaviour_switches
        );
    }
    // The steps dopri5 handed to the default method, and why.
    let mut handed = |steps: u64, substeps: u64, which: String, note: &str| {
        if steps > 0 {
            line += &format!(
                "; {steps} steps {which} taken by extrapolated (order {}, {:.1} base substeps per step{note})",
                crate::sim::stepping::DEFAULT_ORDER,
                substeps as f64 / steps as f64
            );
        }
    };
    handed(
        a.stop_steps,
        a.stop_step_substeps,
        "at an end stop".into(),
        "",
    );
    handed(
        a.stiff_steps,
        a.stiff_step_substeps,
        format!(
            "too stiff for dopri5 (|λ|·h above {} by the mid-run check, first at t = {:.4} s)",
            crate::sim::dopri5::MAX_STIFFNESS,
            a.stiff_from_s.unwrap_or(f64::NAN)
        ),
        ", the rejected attempts included",
    );
    if a.stiffness_checks > 0 {
        line += &format!(
            "; {} mid-run stiffness checks ({} evaluations each)",
            a.stiffness_checks,
            crate::sim::dopri5::KRYLOV_DIM + 1
        );
    }
    let warning = a.warns(st.warn_error_rad).then(|| {
        use crate::sim::stepping::Method;
        // Advice that applies to the run as configured: never the method it already uses.
        let remedy = match st.method {
            Method::Euler => "use a smaller integration.dt_s, or method = \"extrapolated\" (order 5) or \"adaptive\"".to_string(),
            Method::Extrapolated { order } => format!(
                "use a smaller integration.dt_s{}, or method = \"adaptive\" with a tolerance_rad",
                if order < crate::sim::stepping::MAX_ORDER {
                    format!(", a higher integration.order (now {order}; at most {})", crate::sim::stepping::MAX_ORDER)
                } else {
                    String::new()
                }
            ),
            Method::Dopri5 => "use a smaller integration.dt_s, or method = \"extrapolated\"".to_string(),
            Method::Adaptive { tolerance_rad, .. } => {
                if est.is_some_and(|e| e > st.warn_error_rad) {
                    format!("use a smaller integration.tolerance_rad (now {tolerance_rad:e} rad) or integration.dt_s")
                } else {
                    format!("a tolerance below the round-off of the estimate, or a motion that is not smooth there, does this: use a larger integration.tolerance_rad (now {tolerance_rad:e} rad) or a smaller integration.dt_s")
                }
            }
        };
        let mut why = Vec::new();
        if let Some(e) = est.filter(|&e| e > st.warn_error_rad) {
            why.push(format!(
                "the estimated joint-angle error {e:.2e} rad exceeds integration.warn_error_rad = {:e} rad: the step is too coarse for this run",
                st.warn_error_rad
            ));
        }
        if a.unresolved > 0 {
            let tol = match st.method {
                Method::Adaptive { tolerance_rad, .. } => format!(" = {tolerance_rad:e} rad"),
                _ => String::new(),
            };
            why.push(format!(
                "{} pieces of the {} steps did not reach integration.tolerance_rad{tol} even at 1/1024 of a step and were accepted at their estimate (accumulated estimate {})",
                a.unresolved,
                a.steps,
                est.map_or("not available".into(), |e| format!("{e:.2e} rad"))
            ));
        }
        format!("{}: {}; {remedy}", scn.source.display(), why.join("; "))
    });
    (line, warning)
}
