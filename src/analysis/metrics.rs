//! Safety metrics and the verdict of a run with a patient.
//!
//! Per cuff (ISO/TS 15066:2016 Annex A): peak and RMS force, peak pressure
//! |F|/A over the stated contact area, the energy transferred into the patient (∫(F·v_p)⁺dt,
//! the positive work of the cuff force on the patient segment over the run) and the peak
//! contact energy |F|²/(2k) (the energy stored in the soft tissue of stiffness k, Annex A's
//! transferred energy of one contact). Limits: a force or pressure above twice the Table
//! A.2 quasi-static value (the transient limit) at any sample, or above the quasi-static
//! value for longer than `quasi_static_after_s`; the contact energy above the transient
//! Annex A energy (2F)²/(2k) (with the ISO k; with a cuff of the ISO stiffness this is the
//! transient force limit again, said in joules).
//!
//! Per patient joint: peak interaction torque (Jᵀ of the cuff wrenches), excursions past
//! the anatomical range by more than `rom_tolerance_rad`, peak speed against
//! `joint_speed_limit_rad_s` (default 270°/s, the fast Tardieu stretch of §4.4, since no
//! published speed cap for impaired joints exists).
//!
//! The checks read the state after every substep of the run (see
//! [`crate::analysis::outcome::simulate`]), whatever the logging rate: peaks, first violations and
//! their times are those of the simulation, and the log rate only thins what is written.
//! The first violation is the earliest state at which any check fails; a run that
//! diverged has its divergence as its first violation (its numbers are not to be trusted
//! from there on).

use crate::physics::contact::ContactSample;
pub use crate::scenario::limits::{CuffLimits, SafetyLimits};
use crate::scenario::Scenario;
use crate::sim::runner::{CuffSample, PatientSample, RunLog};

/// Metrics of one cuff.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CuffMetrics {
    /// max |F|, N.
    pub peak_force_n: f64,
    /// RMS |F|, N.
    pub rms_force_n: f64,
    /// max |F|/A, N/cm².
    pub peak_pressure_n_per_cm2: f64,
    /// ∫(F·v_p)⁺ dt over the run: the work the cuff did on the patient, J (no limit applies).
    pub transferred_energy_j: f64,
    /// max |F|²/(2k), J.
    pub peak_contact_energy_j: f64,
    /// max |T|, N·m.
    pub peak_torque_nm: f64,
}

/// Metrics of one patient joint.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PatientJointMetrics {
    /// max |interaction torque|, N·m.
    pub peak_interaction_torque_nm: f64,
    /// max |q̇|, rad/s.
    pub peak_speed_rad_s: f64,
    /// Largest excursion beyond the anatomical range, rad (0 inside).
    pub max_rom_excursion_rad: f64,
}

/// Metrics of one contact pair (see [`crate::scenario::contact`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactMetrics {
    /// max |F|, N (normal and friction).
    pub peak_force_n: f64,
    /// When the peak force was reached, s.
    pub peak_force_t_s: f64,
    /// max F_n / patch area, N/cm² (0 without an area: two flat surfaces).
    pub peak_pressure_n_per_cm2: f64,
    /// max F_n²/(2k), J: the energy stored in the region at the peak (ISO/TS 15066 Annex A's
    /// transferred energy).
    pub peak_energy_j: f64,
    /// Deepest penetration, m.
    pub peak_depth_m: f64,
    /// Time in contact over the run, s.
    pub duration_s: f64,
    /// Longest single contact, s.
    pub longest_s: f64,
    /// First touch, s.
    pub first_t_s: Option<f64>,
    /// Whether the contact was ever quasi-static: the body part pressed between this
    /// surface and another (clamped), or touching for longer than `quasi_static_after_s`.
    pub quasi_static: bool,
    /// Whether the body part was ever clamped between this surface and another.
    pub clamped: bool,
    /// The force limit of the contact's class (quasi-static F if it ever was quasi-static,
    /// else the transient 2F), N; `None` for a contact on no body region. Each sample was
    /// judged against the limit of its own class at that instant.
    pub force_limit_n: Option<f64>,
    /// The energy limit of the contact's class, J.
    pub energy_limit_j: Option<f64>,
    /// The pressure limit of the contact's class, N/cm².
    pub pressure_limit_n_per_cm2: Option<f64>,
}

/// A limit exceeded.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// When, s.
    pub t_s: f64,
    /// What (e.g. `cuff forearm: force (transient)`).
    pub what: String,
    /// The value.
    pub value: f64,
    /// The limit.
    pub limit: f64,
}

/// The safety outcome of a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SafetyReport {
    /// Per cuff.
    pub cuffs: Vec<CuffMetrics>,
    /// Per patient joint.
    pub joints: Vec<PatientJointMetrics>,
    /// Per contact pair, in the scenario's pair order (empty without contact).
    pub contacts: Vec<ContactMetrics>,
    /// Every violation's first occurrence, per check, in time order.
    pub violations: Vec<Violation>,
    /// Where the simulation diverged, if it did: the state named went non-finite or past
    /// its bound at `t_s`.
    pub divergence: Option<Violation>,
}

impl SafetyReport {
    /// PASS when nothing was violated and the run did not diverge.
    pub fn pass(&self) -> bool {
        self.violations.is_empty() && self.divergence.is_none()
    }

    /// The first violation: the divergence if the run diverged, else the earliest limit
    /// crossed.
    pub fn first(&self) -> Option<&Violation> {
        self.divergence.as_ref().or(self.violations.first())
    }

    /// Every violation in time order, the divergence (the last state of a diverged run)
    /// included.
    pub fn all(&self) -> Vec<&Violation> {
        self.violations.iter().chain(&self.divergence).collect()
    }
}

/// Evaluates the safety metrics and limits of a run of `scn` kept in memory.
pub fn evaluate(scn: &Scenario, log: &RunLog) -> SafetyReport {
    let mut monitor = SafetyMonitor::new(scn);
    for k in 0..log.cuffs.len() {
        monitor.push(log.times_s[k], &log.cuffs[k], &log.patient[k]);
    }
    monitor.finish()
}

/// The safety metrics and limits evaluated sample by sample as a run goes, so a streamed
/// run needs no more memory than a short one. [`evaluate`] over a whole log gives the same.
pub struct SafetyMonitor<'a> {
    scn: &'a Scenario,
    report: SafetyReport,
    /// The limits flagged so far, so that a limit held exceeded formats its line once.
    seen: Vec<Limit>,
    above_force_since: Vec<Option<f64>>,
    above_pressure_since: Vec<Option<f64>>,
    /// ∫|F|² dt per cuff, for the RMS.
    sq: Vec<f64>,
    /// The previous sample's time.
    prev_t: Option<f64>,
    /// Per cuff, the previous sample's positive power and |F| (valid once `prev_t` is).
    prev: Vec<(f64, f64)>,
    first_t: Option<f64>,
    /// Per pair, when its current contact began (`None` while not touching).
    touching_since: Vec<Option<f64>>,
    prev_contact_t: Option<f64>,
    /// Per pair, the unit force direction on its body part in this sample (zero when not
    /// touching), for clamping.
    dirs: Vec<nalgebra::Vector3<f64>>,
}

/// One limit of one cuff or patient joint (by index): each is reported once, at its first
/// violation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Limit {
    ForceTransient(usize),
    PressureTransient(usize),
    QuasiStatic(usize, &'static str),
    ContactEnergy(usize),
    RangeOfMotion(usize),
    Speed(usize),
    InteractionTorque(usize),
    ContactForce(usize, bool),
    ContactPressure(usize, bool),
    ContactEnergy2(usize, bool),
}

/// Limits per cuff and per patient joint, for the room `seen` is given up front.
const LIMITS_PER_CUFF: usize = 5;
const LIMITS_PER_JOINT: usize = 3;

impl<'a> SafetyMonitor<'a> {
    /// A monitor for the patient and the body contacts of `scn` (it does nothing without
    /// either).
    pub fn new(scn: &'a Scenario) -> Self {
        let np = scn.contact.as_ref().map_or(0, |c| c.pairs.len());
        let (nc, nj) = scn
            .patient
            .as_ref()
            .map_or((0, 0), |p| (p.cuffs.len(), p.model.joints.len()));
        SafetyMonitor {
            scn,
            report: SafetyReport {
                cuffs: vec![CuffMetrics::default(); nc],
                joints: vec![PatientJointMetrics::default(); nj],
                contacts: vec![ContactMetrics::default(); np],
                violations: Vec::new(),
                divergence: None,
            },
            seen: Vec::with_capacity(LIMITS_PER_CUFF * nc + LIMITS_PER_JOINT * nj + 6 * np),
            above_force_since: vec![None; nc],
            above_pressure_since: vec![None; nc],
            sq: vec![0.0; nc],
            prev_t: None,
            prev: vec![(0.0, 0.0); nc],
            first_t: None,
            touching_since: vec![None; np],
            prev_contact_t: None,
            dirs: vec![nalgebra::Vector3::zeros(); np],
        }
    }

    /// The next state's contacts (in time order, one sample per pair) with the cuffs of the
    /// same state: peaks, durations, the contact's class (transient, or quasi-static when
    /// the body part is clamped between two surfaces — another contact or a cuff pushing it
    /// from the opposite side — or the contact lasts longer than `quasi_static_after_s`)
    /// and the ISO/TS 15066 limits of its region for that class (Table A.2: quasi-static F
    /// and p; transient twice them; energy F²/(2k) at the Table A.3 k).
    pub fn push_contacts(&mut self, t: f64, contacts: &[ContactSample], cuffs: &[CuffSample]) {
        let scn: &'a Scenario = self.scn;
        let Some(setup) = &scn.contact else {
            return;
        };
        let dt = self.prev_contact_t.map_or(0.0, |p| t - p);
        self.prev_contact_t = Some(t);
        for (i, c) in contacts.iter().enumerate() {
            self.dirs[i] = if c.touching() {
                c.normal * setup.body_sign(i)
            } else {
                nalgebra::Vector3::zeros()
            };
        }
        let lim_qs_after = scn.safety.quasi_static_after_s;
        for (i, (c, info)) in contacts.iter().zip(&setup.pairs).enumerate() {
            let touching = c.touching();
            let m = &mut self.report.contacts[i];
            if !touching {
                self.touching_since[i] = None;
                continue;
            }
            let since = *self.touching_since[i].get_or_insert(t);
            m.first_t_s.get_or_insert(t);
            m.duration_s += dt.min(t - since);
            m.longest_s = m.longest_s.max(t - since);
            // Clamped: the same body part pushed from (roughly) the opposite side by another
            // contact in this state.
            let clamped = info.body_shape.is_some_and(|body| {
                setup.model.pairs.iter().enumerate().any(|(j, pj)| {
                    j != i
                        && (pj.a == body || pj.b == body)
                        && self.dirs[j].dot(&self.dirs[i]) < -0.5
                })
            });
            // A cuff on the same patient segment pressing it against this contact.
            let cuffed = info.body_shape.is_some_and(|b| {
                let crate::physics::contact::Owner::Link { link, .. } = setup.model.shapes[b].owner
                else {
                    return false;
                };
                scn.patient.as_ref().is_some_and(|p| {
                    p.cuffs.iter().zip(cuffs).any(|(cm, cs)| {
                        let f = nalgebra::Vector3::from(cs.force_n);
                        cm.patient_link == link
                            && f.norm() > 0.0
                            && f.dot(&self.dirs[i]) < -0.5 * f.norm()
                    })
                })
            });
            let clamped = clamped || cuffed;
            let quasi_static = clamped || t - since > lim_qs_after;
            m.clamped |= clamped;
            m.quasi_static |= quasi_static;
            let f = c.force_n.norm();
            let p = c.pressure_n_per_cm2().unwrap_or(0.0);
            m.peak_depth_m = m.peak_depth_m.max(c.depth_m);
            let Some(region) = info.region else {
                if f > m.peak_force_n {
                    m.peak_force_n = f;
                    m.peak_force_t_s = t;
                }
                m.peak_pressure_n_per_cm2 = m.peak_pressure_n_per_cm2.max(p);
                continue;
            };
            let factor = if quasi_static { 1.0 } else { 2.0 };
            let f_lim = factor * region.iso_force_limit_n();
            let p_lim = factor * region.iso_pressure_limit_n_per_cm2();
            let k = region.iso_stiffness_n_per_m();
            let e = c.normal_force_n * c.normal_force_n / (2.0 * k);
            let e_lim = f_lim * f_lim / (2.0 * k);
            if f > m.peak_force_n {
                m.peak_force_n = f;
                m.peak_force_t_s = t;
            }
            m.peak_pressure_n_per_cm2 = m.peak_pressure_n_per_cm2.max(p);
            m.peak_energy_j = m.peak_energy_j.max(e);
            let class = if quasi_static {
                "quasi-static"
            } else {
                "transient"
            };
            let name = &info.name;
            let rn = region.name();
            if f > f_lim {
                self.flag(
                    t,
                    Limit::ContactForce(i, quasi_static),
                    || format!("contact {name} ({rn}): force ({class})"),
                    f,
                    f_lim,
                );
            }
            if p > p_lim {
                self.flag(
                    t,
                    Limit::ContactPressure(i, quasi_static),
                    || format!("contact {name} ({rn}): pressure ({class})"),
                    p,
                    p_lim,
                );
            }
            if e > e_lim {
                self.flag(
                    t,
                    Limit::ContactEnergy2(i, quasi_static),
                    || format!("contact {name} ({rn}): energy ({class})"),
                    e,
                    e_lim,
                );
            }
        }
    }

    /// Records the first violation of `key`; `what` builds its line only then (a limit
    /// held exceeded for many samples formats nothing after its first).
    fn flag(
        &mut self,
        t_s: f64,
        key: Limit,
        what: impl FnOnce() -> String,
        value: f64,
        limit: f64,
    ) {
        if self.seen.contains(&key) {
            return;
        }
        self.seen.push(key);
        let what = what();
        // Violations are told apart by their line: two limits that read the same (cuffs of
        // one name) are one.
        if self.report.violations.iter().all(|v| v.what != what) {
            self.report.violations.push(Violation {
                t_s,
                what,
                value,
                limit,
            });
        }
    }

    /// The next state (in time order): each cuff and each patient joint at `t`.
    pub fn push(&mut self, t: f64, cuffs: &[CuffSample], patient: &[PatientSample]) {
        // The scenario outlives the monitor's borrow, so the names it lends the lines do
        // not hold `self`.
        let scn: &'a Scenario = self.scn;
        let Some(setup) = &scn.patient else {
            return;
        };
        let lim = &scn.safety;
        self.first_t.get_or_insert(t);
        let dt = self.prev_t.map_or(0.0, |p| t - p);
        for (c, cm) in setup.cuffs.iter().enumerate() {
            let s = &cuffs[c];
            let f = s.force_magnitude_n();
            let p = f / cm.contact_area_cm2;
            let m = &mut self.report.cuffs[c];
            m.peak_force_n = m.peak_force_n.max(f);
            m.peak_pressure_n_per_cm2 = m.peak_pressure_n_per_cm2.max(p);
            m.peak_torque_nm = m
                .peak_torque_nm
                .max(nalgebra::Vector3::from(s.torque_nm).norm());
            // Trapezoidal integrals over the interval since the previous sample.
            if self.prev_t.is_some() {
                let (prev_power, prev_f) = self.prev[c];
                m.transferred_energy_j += 0.5 * (s.power_w.max(0.0) + prev_power) * dt;
                self.sq[c] += 0.5 * (f * f + prev_f * prev_f) * dt;
            }
            self.prev[c] = (s.power_w.max(0.0), f);
            let energy = f * f / (2.0 * cm.stiffness_n_per_m);
            m.peak_contact_energy_j = m.peak_contact_energy_j.max(energy);
            let Some(l) = lim.cuffs.get(c).copied() else {
                continue;
            };
            let name = &cm.name;
            if f > 2.0 * l.force_limit_n {
                self.flag(
                    t,
                    Limit::ForceTransient(c),
                    || format!("cuff {name}: force (transient)"),
                    f,
                    2.0 * l.force_limit_n,
                );
            }
            if p > 2.0 * l.pressure_limit_n_per_cm2 {
                self.flag(
                    t,
                    Limit::PressureTransient(c),
                    || format!("cuff {name}: pressure (transient)"),
                    p,
                    2.0 * l.pressure_limit_n_per_cm2,
                );
            }
            for (value, limit, what) in [
                (f, l.force_limit_n, "force"),
                (p, l.pressure_limit_n_per_cm2, "pressure"),
            ] {
                let since = if what == "force" {
                    &mut self.above_force_since[c]
                } else {
                    &mut self.above_pressure_since[c]
                };
                if value > limit {
                    let t0 = *since.get_or_insert(t);
                    if t - t0 > lim.quasi_static_after_s {
                        self.flag(
                            t,
                            Limit::QuasiStatic(c, what),
                            || format!("cuff {name}: {what} (quasi-static)"),
                            value,
                            limit,
                        );
                    }
                } else {
                    *since = None;
                }
            }
            if energy > l.contact_energy_limit_j {
                self.flag(
                    t,
                    Limit::ContactEnergy(c),
                    || format!("cuff {name}: contact energy"),
                    energy,
                    l.contact_energy_limit_j,
                );
            }
        }
        self.prev_t = Some(t);
        for (i, pj) in setup.model.joints.iter().enumerate() {
            let s = &patient[i];
            let m = &mut self.report.joints[i];
            let [lo, hi] = pj.passive.rom_rad;
            let exc = (lo - s.q_rad).max(s.q_rad - hi).max(0.0);
            m.max_rom_excursion_rad = m.max_rom_excursion_rad.max(exc);
            m.peak_speed_rad_s = m.peak_speed_rad_s.max(s.qd_rad_s.abs());
            m.peak_interaction_torque_nm = m.peak_interaction_torque_nm.max(s.interaction_nm.abs());
            let name = &pj.name;
            if exc > lim.rom_tolerance_rad {
                self.flag(
                    t,
                    Limit::RangeOfMotion(i),
                    || format!("patient {name}: range of motion exceeded (rad past the limit)"),
                    exc,
                    lim.rom_tolerance_rad,
                );
            }
            if s.qd_rad_s.abs() > lim.joint_speed_limit_rad_s {
                self.flag(
                    t,
                    Limit::Speed(i),
                    || format!("patient {name}: speed"),
                    s.qd_rad_s.abs(),
                    lim.joint_speed_limit_rad_s,
                );
            }
            if let Some(tl) = lim.interaction_torque_limit_nm {
                if s.interaction_nm.abs() > tl {
                    self.flag(
                        t,
                        Limit::InteractionTorque(i),
                        || format!("patient {name}: interaction torque"),
                        s.interaction_nm.abs(),
                        tl,
                    );
                }
            }
        }
    }

    /// The report over every sample pushed.
    pub fn finish(mut self) -> SafetyReport {
        // A contact's limits are those of its class: quasi-static once it ever was.
        if let Some(setup) = &self.scn.contact {
            for (m, info) in self.report.contacts.iter_mut().zip(&setup.pairs) {
                let Some(region) = info.region.filter(|_| m.first_t_s.is_some()) else {
                    continue;
                };
                let factor = if m.quasi_static { 1.0 } else { 2.0 };
                let f = factor * region.iso_force_limit_n();
                m.force_limit_n = Some(f);
                m.pressure_limit_n_per_cm2 = Some(factor * region.iso_pressure_limit_n_per_cm2());
                m.energy_limit_j = Some(f * f / (2.0 * region.iso_stiffness_n_per_m()));
            }
        }
        let span = match (self.prev_t, self.first_t) {
            (Some(last), Some(first)) => last - first,
            _ => 0.0,
        };
        for (c, m) in self.report.cuffs.iter_mut().enumerate() {
            m.rms_force_n = if span > 0.0 {
                (self.sq[c] / span).sqrt()
            } else {
                0.0
            };
        }
        self.report
    }
}

/// The printed contact table: every pair that touched (empty without contact).
fn contact_table(scn: &Scenario, r: &SafetyReport) -> String {
    let Some(setup) = &scn.contact else {
        return String::new();
    };
    let mut s = String::new();
    for (info, m) in setup.pairs.iter().zip(&r.contacts) {
        let Some(first) = m.first_t_s else {
            continue;
        };
        if s.is_empty() {
            s = format!(
                "{:<40} {:<10} {:<12} {:>9} {:>11} {:>11} {:>14} {:>11} {:>10}\n",
                "contact",
                "region",
                "class",
                "first [s]",
                "peak F [N]",
                "F limit [N]",
                "peak p [N/cm2]",
                "energy [J]",
                "E lim [J]"
            );
        }
        let or_na = |v: Option<f64>, p: usize| v.map_or("n/a".into(), |x| format!("{x:.p$}"));
        s.push_str(&format!(
            "{:<40} {:<10} {:<12} {:>9.4} {:>11.2} {:>11} {:>14.2} {:>11.4} {:>10}\n",
            info.name,
            info.region.map_or("-", |r| r.name()),
            if m.quasi_static {
                "quasi-static"
            } else {
                "transient"
            },
            first,
            m.peak_force_n,
            or_na(m.force_limit_n, 1),
            m.peak_pressure_n_per_cm2,
            m.peak_energy_j,
            or_na(m.energy_limit_j, 3),
        ));
    }
    s
}

/// The printed safety table.
pub fn table(scn: &Scenario, r: &SafetyReport) -> String {
    let contacts = contact_table(scn, r);
    let Some(setup) = &scn.patient else {
        return contacts + &verdict_line(r);
    };
    let mut s = contacts;
    s.push_str(&format!(
        "{:<12} {:>11} {:>11} {:>11} {:>14} {:>15} {:>13} {:>14}\n",
        "cuff",
        "peak F [N]",
        "F limit [N]",
        "rms F [N]",
        "peak p [N/cm2]",
        "contact E [J]",
        "E limit [J]",
        "transferred [J]"
    ));
    for (c, cm) in setup.cuffs.iter().enumerate() {
        let m = &r.cuffs[c];
        let l = scn.safety.cuffs.get(c);
        let or_na = |v: Option<f64>, p: usize| v.map_or("n/a".into(), |x| format!("{x:.p$}"));
        s.push_str(&format!(
            "{:<12} {:>11.3} {:>11} {:>11.3} {:>14.4} {:>15.4e} {:>13} {:>14.4e}\n",
            cm.name,
            m.peak_force_n,
            or_na(l.map(|l| l.force_limit_n), 1),
            m.rms_force_n,
            m.peak_pressure_n_per_cm2,
            m.peak_contact_energy_j,
            or_na(l.map(|l| l.contact_energy_limit_j), 4),
            m.transferred_energy_j,
        ));
    }
    s.push_str(&format!(
        "{:<12} {:>18} {:>16} {:>18}\n",
        "patient", "peak tau_int [N.m]", "peak speed [r/s]", "ROM excursion [rad]"
    ));
    for (i, pj) in setup.model.joints.iter().enumerate() {
        let m = &r.joints[i];
        s.push_str(&format!(
            "{:<12} {:>18.4} {:>16.4} {:>18.4}\n",
            pj.name, m.peak_interaction_torque_nm, m.peak_speed_rad_s, m.max_rom_excursion_rad
        ));
    }
    s.push_str(&verdict_line(r));
    s
}

/// `verdict: PASS` or `verdict: FAIL: …` naming the first violation (or the divergence).
pub fn verdict_line(r: &SafetyReport) -> String {
    match (&r.divergence, r.first()) {
        (_, None) => "verdict: PASS\n".into(),
        (Some(d), _) => format!(
            "verdict: FAIL: at t = {:.6} s {} = {:.4e}{}\n",
            d.t_s,
            d.what,
            d.value,
            r.violations
                .first()
                .map(|v| format!(
                    " (earlier: {} = {:.4} > limit {:.4} at t = {:.4} s)",
                    v.what, v.value, v.limit, v.t_s
                ))
                .unwrap_or_default()
        ),
        (None, Some(v)) => format!(
            "verdict: FAIL: first violation at t = {:.4} s: {} = {:.4} > limit {:.4}\n",
            v.t_s, v.what, v.value, v.limit
        ),
    }
}

/// How far the hand path of `log` strays from that of `reference` (the same patient
/// unstrapped) at equal times: (max, RMS) of |x_hand − x_hand,ref|, m.
pub fn path_deviation(log: &RunLog, reference: &RunLog) -> (f64, f64) {
    let mut d = PathDeviation::new(&reference.hand_m);
    for &h in &log.hand_m {
        d.push(h);
    }
    d.finish()
}

/// [`path_deviation`] sample by sample as a run goes, against a reference hand path held in
/// memory (three numbers per sample).
#[derive(Debug, Clone)]
pub struct PathDeviation<'a> {
    reference: &'a [[f64; 3]],
    k: usize,
    max: f64,
    sum_sq: f64,
}

impl<'a> PathDeviation<'a> {
    /// Against `reference`, the hand position at each logged sample of the unstrapped run.
    pub fn new(reference: &'a [[f64; 3]]) -> Self {
        PathDeviation {
            reference,
            k: 0,
            max: 0.0,
            sum_sq: 0.0,
        }
    }

    /// The hand position at the next logged sample (samples past the reference's end are
    /// not compared).
    pub fn push(&mut self, hand_m: [f64; 3]) {
        if let Some(r) = self.reference.get(self.k) {
            let d = (nalgebra::Vector3::from(hand_m) - nalgebra::Vector3::from(*r)).norm();
            self.max = self.max.max(d);
            self.sum_sq += d * d;
            self.k += 1;
        }
    }

    /// (max, RMS) over the samples compared, m; (0, 0) if none.
    pub fn finish(&self) -> (f64, f64) {
        if self.k == 0 {
            return (0.0, 0.0);
        }
        (self.max, (self.sum_sq / self.k as f64).sqrt())
    }
}

/// Whether the patient moves voluntarily (a reach), so that the transparency figures
/// (deviation from the unassisted path) mean something.
pub fn has_reach(scn: &Scenario) -> bool {
    scn.patient.as_ref().is_some_and(|p| {
        p.model
            .behaviours
            .iter()
            .any(|b| matches!(b, crate::patient::Behaviour::Reach(_)))
    })
}
