//! The articulated-body engine per call (`cargo bench --bench articulated`): one ABA
//! forward evaluation and one RK4 step (four evaluations) of
//! `svasim::physics::articulated`, beside one forward evaluation of the reference
//! (`svasim::physics::reference::Dynamics`: n + 1 RNEA calls and a dense Cholesky solve), on the
//! bench rig's 1-DoF arm, the two-link arm and the 7-joint chain. Short measurement times:
//! the whole run takes well under a minute.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::time::Duration;
use svasim::physics::articulated::{ArticulatedData, ArticulatedModel};
use svasim::physics::reference::Dynamics;
use svasim::scenario;

fn bench_engine(c: &mut Criterion) {
    let cases = [
        ("bench rig (1 DoF)", "scenarios/thesis_step.toml"),
        ("two-link (2 DoF)", "scenarios/two_link_release.toml"),
        ("chain (7 DoF)", "scenarios/chain7_release.toml"),
    ];
    let mut g = c.benchmark_group("articulated");
    g.warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(1200))
        .sample_size(30);
    for (robot, rel) in cases {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
        let scn = scenario::load(&p).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let damping: Vec<f64> = scn.joints.iter().map(|j| j.damping_nms_per_rad).collect();
        let m = ArticulatedModel::new(&scn.robot, scn.gravity_m_s2, &damping).unwrap();
        let mut d = ArticulatedData::new(&m);
        let reference = Dynamics::new(&scn.robot, scn.gravity_m_s2, &damping);
        let n = m.ndofs();
        // A moving state, so that no term is zero.
        let q: Vec<f64> = (0..n).map(|i| 0.5 - 0.13 * i as f64).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.8 + 0.21 * i as f64).collect();
        let tau = vec![0.1; n];
        let mut qdd = vec![0.0; n];
        g.bench_function(format!("{robot} / ABA forward"), |b| {
            b.iter(|| {
                m.forward(&mut d, black_box(&q), black_box(&qd), &tau, &[], &mut qdd);
                black_box(qdd[0])
            })
        });
        let (mut qs, mut vs) = (q.clone(), qd.clone());
        g.bench_function(format!("{robot} / RK4 step (ABA)"), |b| {
            b.iter(|| {
                // Restart from the same state so the cost does not drift with the motion.
                qs.copy_from_slice(&q);
                vs.copy_from_slice(&qd);
                m.rk4_step(&mut d, &mut qs, &mut vs, &tau, 1e-3);
                black_box(qs[0])
            })
        });
        g.bench_function(format!("{robot} / reference forward"), |b| {
            b.iter(|| black_box(reference.forward(black_box(&q), black_box(&qd), &tau)))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_engine);
criterion_main!(benches);
