//! `svasim sweep` on the thesis damper grid reproduces Table 5 from simulated steady states.

use crate::common::at;
use svasim::actuator::thesis;
use svasim::analysis::sweep;

#[test]
fn the_simulated_damper_grid_reproduces_table_5() {
    let result = sweep::run(&at("scenarios/thesis_damper_grid.toml")).unwrap();
    assert_eq!(result.points.len(), 9);
    assert!(result.points.iter().all(|p| p.steady[0].settled));
    let t = result.thesis_tables().expect("a full B1 × B2 grid");
    for i in 0..3 {
        for k in 0..3 {
            let sim = t.simulated[i][k];
            let printed = thesis::TABLE5_EXPECTED_RATIO[i][k];
            assert!(
                (sim - printed).abs() <= 1e-3,
                "row {i} column {k}: simulated {sim:.5}, thesis Table 5 {printed}"
            );
            // The Table 6 analogue divides the measured Table 4 by the simulation.
            let ratio = t.measured_over_simulated()[i][k];
            assert!((ratio * sim - thesis::TABLE4_MEASURED_RATIO[i][k]).abs() < 1e-12);
        }
    }
}
