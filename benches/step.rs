//! Raw step cost per engine, robot and stepping method, with the shipped actuators and with
//! every joint passive (`cargo bench --bench step`). One iteration advances a fresh run by
//! `STEPS` steps of the scenario's dt (each of its `substeps`); criterion reports the time per iteration, so the
//! cost of one step is that divided by `STEPS`.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use svasim::actuator::ActuatorModel;
use svasim::physics::EngineKind;
use svasim::scenario::{self, Scenario};
use svasim::sim::runner::Sim;
use svasim::sim::stepping::Method;

const STEPS: usize = 200;

fn load(rel: &str) -> Scenario {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    scenario::load(&p).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn passive(mut scn: Scenario) -> Scenario {
    for j in &mut scn.joints {
        j.actuator = ActuatorModel::None;
    }
    scn.controller = None;
    scn
}

fn bench_steps(c: &mut Criterion) {
    let cases = [
        ("bench rig (1 DoF)", "scenarios/thesis_step.toml"),
        ("rehab planar 2-DoF + patient", "scenarios/spasm_elbow.toml"),
        ("exo 4-DoF + patient", "scenarios/exo4_hold.toml"),
        ("chain 7-DoF", "scenarios/chain7_sva.toml"),
    ];
    let methods = [
        ("euler", Method::Euler),
        ("extrapolated-4", Method::Extrapolated { order: 4 }),
        (
            "extrapolated-5 (default)",
            Method::Extrapolated { order: 5 },
        ),
        (
            "adaptive-1e-8",
            Method::Adaptive {
                tolerance_rad: 1e-8,
                max_order: 6,
            },
        ),
    ];
    let mut g = c.benchmark_group(format!("{STEPS} steps"));
    g.sample_size(20);
    for engine in [EngineKind::Articulated, EngineKind::Rapier] {
        for (robot, path) in cases {
            let shipped = load(path);
            for (actuators, base) in [("SVA", shipped.clone()), ("passive", passive(shipped))] {
                for (mname, method) in methods {
                    let mut scn = base.clone();
                    scn.stepping.method = method;
                    scn.engine = engine;
                    // The scenario's own substeps.
                    let h = scn.dt_s / scn.substeps as f64;
                    let name = format!("{} / {robot} / {actuators} / {mname}", engine.name());
                    g.bench_function(name, |b| {
                        b.iter_batched(
                            || Sim::new(&scn).expect("the scenario builds"),
                            |mut sim| {
                                for _ in 0..STEPS {
                                    sim.control(&scn);
                                    for _ in 0..scn.substeps {
                                        sim.advance(&scn, h).expect("the run does not diverge");
                                    }
                                }
                                sim
                            },
                            BatchSize::SmallInput,
                        )
                    });
                }
            }
        }
    }
    g.finish();
}

criterion_group!(benches, bench_steps);
criterion_main!(benches);
