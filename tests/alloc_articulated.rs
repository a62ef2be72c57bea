//! The articulated-body engine, and the run loop of a patient scenario around it,
//! allocate nothing per step: a counting global allocator (its own test binary, so no
//! other test's allocations are seen) around every per-step function, after the model and
//! its data are built, and around the steps of whole shipped scenarios after a warm-up.
//!
//! The count is per thread (a const-initialised thread-local `Cell`, which itself never
//! allocates), so the test harness's other threads cannot disturb it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::DMatrix;
use svasim::physics::articulated::{ArticulatedData, ArticulatedModel, ExternalWrench};
use svasim::physics::{DofLoad, EngineKind};
use svasim::sim::runner::{Logging, Run, RunLog};
use svasim::sim::stepping::Method;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    // `try_with`: during thread teardown the slot may be gone; those allocations are not
    // the engine's.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every call is forwarded unchanged to the system allocator; the counter only
// observes.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

/// Allocations made by `f` on this thread.
fn count(f: impl FnOnce()) -> usize {
    let before = allocations();
    f();
    allocations() - before
}

#[test]
fn the_counter_sees_an_allocation() {
    // Not vacuous: a Vec counts.
    let n = count(|| {
        let v: Vec<u64> = std::hint::black_box(vec![1, 2, 3]);
        drop(v);
    });
    assert_eq!(n, 1);
}

#[test]
fn no_per_step_function_allocates() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/arm4.urdf");
    let model = svasim::model::load_urdf(&path).unwrap();
    let n = model.moving_joints().count();
    let m = ArticulatedModel::new(&model, [0.0, 0.0, -9.81], &vec![0.05; n])
        .unwrap()
        .with_armature(&vec![1e-3; n])
        .unwrap();
    let mut d = ArticulatedData::new(&m);
    let q: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
    let mut qd: Vec<f64> = (0..n).map(|i| 0.5 - 0.2 * i as f64).collect();
    let tau = vec![0.1; n];
    let loads = vec![
        DofLoad {
            force: 0.2,
            damping: 3.0
        };
        n
    ];
    let w = [ExternalWrench {
        link: model.links.len() - 1,
        point_m: [0.1, 0.2, 0.3],
        force_n: [1.0, 0.0, -2.0],
        torque_nm: [0.0, 0.1, 0.0],
    }];
    let mut out = vec![0.0; n];
    let mut mm = DMatrix::zeros(n, n);
    let mut qs = q.clone();
    assert_eq!(
        count(|| m.forward(&mut d, &q, &qd, &tau, &w, &mut out)),
        0,
        "forward"
    );
    assert!(out.iter().all(|x| x.is_finite()) && out.iter().any(|x| *x != 0.0));
    assert_eq!(
        count(|| m.forward_implicit(&mut d, 1e-3, &q, &qd, &loads, &w, &mut out)),
        0,
        "forward_implicit"
    );
    let qdd = out.clone();
    assert_eq!(
        count(|| m.inverse(&mut d, &q, &qd, &qdd, &w, &mut out)),
        0,
        "inverse"
    );
    assert_eq!(
        count(|| m.mass_matrix(&mut d, &q, &mut mm)),
        0,
        "mass_matrix"
    );
    assert!(mm[(0, 0)] > 0.0);
    assert_eq!(
        count(|| {
            std::hint::black_box(m.link_poses(&mut d, &q));
        }),
        0,
        "link_poses"
    );
    assert_eq!(
        count(|| {
            std::hint::black_box(m.energy(&mut d, &q, &qd));
        }),
        0,
        "energy"
    );
    assert_eq!(
        count(|| m.rk4_step(&mut d, &mut qs, &mut qd, &tau, 1e-3)),
        0,
        "rk4_step"
    );
    assert_ne!(qs, q, "the step moved the arm");
    assert_eq!(
        count(|| {
            std::hint::black_box(m.rk4_step_with_error(&mut d, &mut qs, &mut qd, &tau, 1e-3));
        }),
        0,
        "rk4_step_with_error"
    );
}

/// Steps taken before counting: the first steps size the buffers that grow to the run's
/// needs once (the patient's delay line doubles until it holds its longest delay's window,
/// 60 ms for `reach_assist`'s reach, and the snapshots' copies of it follow).
const WARM_UP_STEPS: usize = 100;

/// What the counted steps of one run did.
struct Counted {
    /// Allocations over the steps after the warm-up but the last.
    steps: usize,
    /// Allocations of the last step (it keeps the final frame in the log).
    last: usize,
    /// End-stop contacts located in the counted steps.
    contacts: u64,
    /// Adaptive splits in the counted steps.
    splits: u64,
    /// Whether dopri5 checked the stiffness and handed steps to the default method in the
    /// counted steps.
    stiff: bool,
}

/// Runs `scn` as `runner::run(scn, Logging::FinalOnly)` does (the same log, the same
/// loop), one step at a time, counting after the warm-up.
fn count_run(label: &str, scn: &svasim::scenario::Scenario) -> Counted {
    let mut log = RunLog::for_run(scn, Logging::FinalOnly);
    let mut run = Run::new(scn, Logging::FinalOnly, &mut log).unwrap();
    let n = run.n_steps();
    assert!(n > WARM_UP_STEPS + 1, "{label}: {n} steps");
    for _ in 0..WARM_UP_STEPS {
        assert!(run.step().unwrap());
    }
    let warm = run.sim().stepper.report;
    let before = allocations();
    for _ in WARM_UP_STEPS + 1..n {
        // No assert inside the counted steps: a failure message would allocate.
        let _ = run.step().unwrap();
    }
    let steps = allocations() - before;
    let last = count(|| assert!(run.step().unwrap()));
    assert!(
        !run.step().unwrap(),
        "{label}: the run ends after its steps"
    );
    let report = run.sim().stepper.report;
    run.finish().unwrap();
    assert_eq!(log.samples.len(), 1, "{label}: the final sample alone");
    let counted = Counted {
        steps,
        last,
        contacts: report.stop_contacts - warm.stop_contacts,
        splits: report.splits - warm.splits,
        stiff: report.stiffness_checks > warm.stiffness_checks
            && report.stiff_steps > warm.stiff_steps,
    };
    println!(
        "{label}: {steps} allocations over steps {}..{} (after {WARM_UP_STEPS} warm-up steps; \
         {} end-stop contacts located and {} adaptive splits there), {last} on the final \
         step (the log's copy of its frame)",
        WARM_UP_STEPS + 1,
        n - 1,
        counted.contacts,
        counted.splits,
    );
    counted
}

/// The explicit method's run loop (`method = "dopri5"`: its stages, the reuse of the last
/// stage, the rotors' state written back) allocates nothing per step after the warm-up, on
/// the 7-SVA chain and the bench rig; nor does it on the bench rig with its shaft stopped
/// at ±0.3 rad, whose contact is located in the counted steps (at 0.24 s) and whose steps
/// at the stop are extrapolated; nor on a motion that stiffens (`tests/data/
/// dopri5_stiffening.toml`), whose mid-run stiffness checks (Arnoldi's method, a Schur
/// decomposition on the stack) and hand-over to the default method are in the counted
/// steps.
#[test]
fn the_dopri5_run_loop_allocates_nothing_per_step() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for (rel, stops) in [
        ("scenarios/chain7_sva.toml", None),
        ("scenarios/thesis_step.toml", None),
        ("scenarios/thesis_step.toml", Some([-0.3, 0.3])),
        ("tests/data/dopri5_stiffening.toml", None),
    ] {
        let mut scn = svasim::scenario::load(&root.join(rel)).unwrap();
        scn.stepping.method = Method::Dopri5;
        if let Some([lower, upper]) = stops {
            let j = &mut scn.robot.joints[0];
            j.kind = svasim::model::JointKind::Revolute;
            j.limit = Some(svasim::model::PositionLimit { lower, upper });
        }
        let label = format!("{rel} (dopri5, stops {stops:?})");
        let c = count_run(&label, &scn);
        assert_eq!(c.steps, 0, "{label}: allocations in the counted steps");
        assert!(c.last <= 3, "{label}: {} on the final step", c.last);
        assert_eq!(c.contacts, u64::from(stops.is_some()), "{label}");
        assert_eq!(c.stiff, rel.contains("stiffening"), "{label}: handed over");
    }
}

/// The run loop of shipped patient scenarios, stepped exactly as
/// `runner::run(scn, Logging::FinalOnly)` steps it, allocates nothing per step after the
/// warm-up: spasm, cuffs and the 4-DoF exoskeleton with its patient (`exo4_hold`), the
/// elbow spasm (`spasm_elbow`), an end-stop contact located mid-run (`endstop_impact`,
/// whose limit events are raised in the counted steps too; also under the Euler method
/// with its sampled error estimate and the adaptive one with its splits), and the delay
/// lines of a reach (`reach_assist`, 60 ms) and of spasticity (`passive_rom`, 30 ms). The
/// final step keeps its one frame in the log, so it may allocate the log's copies of it.
#[test]
fn a_patient_scenario_run_loop_allocates_nothing_per_step() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let load = |rel: &str| {
        let scn = svasim::scenario::load(&root.join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert!(scn.patient.is_some(), "{rel}: a patient scenario");
        assert_eq!(scn.engine, EngineKind::Articulated, "{rel}");
        scn
    };
    let mut counts = Vec::new();
    for rel in [
        "scenarios/exo4_hold.toml",
        "scenarios/spasm_elbow.toml",
        "scenarios/endstop_impact.toml",
        "scenarios/reach_assist.toml",
        "scenarios/passive_rom.toml",
    ] {
        counts.push((rel.to_string(), count_run(rel, &load(rel))));
    }
    for (name, method) in [
        ("euler", Method::Euler),
        (
            "adaptive",
            Method::Adaptive {
                tolerance_rad: 1e-10,
                max_order: 6,
            },
        ),
    ] {
        let mut scn = load("scenarios/endstop_impact.toml");
        scn.stepping.method = method;
        let label = format!("scenarios/endstop_impact.toml ({name})");
        let counted = count_run(&label, &scn);
        counts.push((label, counted));
    }
    for (label, c) in &counts {
        if label.contains("endstop_impact") {
            assert!(
                c.contacts > 0,
                "{label}: the contact is located in the counted steps"
            );
        }
        if label.contains("adaptive") {
            assert!(
                c.splits > 0,
                "{label}: steps are split in the counted steps"
            );
        }
    }
    for (label, c) in counts {
        assert_eq!(c.steps, 0, "{label}: allocations in the counted steps");
        // The log keeps the final frame: its joints, cuffs and patient joints copied.
        assert!(
            c.last <= 3,
            "{label}: {} allocations on the final step",
            c.last
        );
    }
}

/// The full-rate checks around the loop (`outcome::simulate`, as `svasim run` runs a
/// scenario: the safety monitor, the task monitor and the limit events at every substep)
/// allocate nothing per state either: a run twice as long allocates exactly as much. (The
/// loop is not open step by step there, so the whole runs are counted.)
#[test]
fn the_full_rate_checks_allocate_nothing_per_state() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for rel in [
        "scenarios/exo4_hold.toml",
        "scenarios/endstop_impact.toml",
        "scenarios/reach_assist.toml",
    ] {
        let mut scn =
            svasim::scenario::load(&root.join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let mut runs = [(0.3, 0), (0.6, 0)];
        for (duration_s, n) in &mut runs {
            scn.duration_s = *duration_s;
            *n = count(|| {
                let (_, outcome) =
                    svasim::analysis::outcome::simulate_in_memory(&scn, Logging::FinalOnly, None)
                        .unwrap();
                assert!(outcome.complete());
            });
        }
        println!(
            "{rel}: {} allocations in a {} s run, {} in a {} s one",
            runs[0].1, runs[0].0, runs[1].1, runs[1].0
        );
        assert_eq!(runs[0].1, runs[1].1, "{rel}: allocations grow with the run");
    }
}
