//! The .rrd that `run` writes, decoded with rerun's own decoder.

use crate::common::{scratch, svasim};
use svasim::record;

#[test]
fn the_recording_holds_every_documented_path_with_one_row_per_step() {
    let out = scratch("rrd");
    let (ok, _, stderr) = svasim(&[
        "run",
        "scenarios/thesis_step.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let scalars = record::read_rrd_scalars(&out.join("thesis_step.rrd")).unwrap();
    let csv = std::fs::read_to_string(out.join("thesis_step.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    for (c, col) in header.iter().enumerate().skip(1) {
        let (joint, channel) = col.split_once('.').unwrap();
        let path = format!("joints/{joint}/{channel}");
        let series = scalars
            .get(&path)
            .or_else(|| scalars.get(&format!("/{path}")))
            .unwrap_or_else(|| panic!("{path} missing; have {:?}", scalars.keys()));
        assert_eq!(series.len(), rows.len(), "{path}: one row per logged step");
        for (k, &(t, v)) in series.iter().enumerate() {
            assert!(
                (t - rows[k][0]).abs() < 1e-9,
                "{path} time {t} vs {}",
                rows[k][0]
            );
            assert_eq!(v, rows[k][c], "{path} row {k}");
        }
    }
}
