//! Rerun `.rrd` recordings of a [`SeriesLog`] in one call, and the pieces the streaming
//! writer and the reader share.

use std::path::Path;

use rerun::{EntityPath, EntityPathPart};

pub use super::format::{SIM_TIME, STEP};
use super::stream::{RecordingLayout, RrdStream, RrdTarget, SeriesSpec};
use super::{RecordError, SeriesLog};

/// The canonical form rerun gives an entity path, as used for the keys of
/// [`super::read_rrd`]: a leading `/`, parts separated by single slashes, special
/// characters escaped (`joints/elbow/q` → `/joints/elbow/q`).
pub fn canonical_entity_path(path: &str) -> String {
    EntityPath::from(path).to_string()
}

/// The entity path made of these parts, each taken literally (a `/` or space in a link
/// name is escaped, not a separator), in canonical form.
pub fn entity_path_of(parts: &[&str]) -> String {
    EntityPath::new(parts.iter().map(|p| EntityPathPart::new(*p)).collect()).to_string()
}

/// Writes `log` as a Rerun recording, atomically.
///
/// Each series becomes one entity holding `Scalars`, one row per sample, on two timelines:
/// [`SIM_TIME`] (a duration; rerun stores it as whole nanoseconds, so times are rounded to
/// 1 ns) and [`STEP`] (the sample index). Each entity also gets a static `SeriesLines` whose
/// name is the series' `csv_column`, so the viewer labels the plot. Data is sent in columns
/// of `ROWS_PER_CHUNK` (16384) rows, not row by row.
///
/// Errors if `app_id` is empty, a series has not one value per sample time, an entity path
/// is malformed or used twice, or a time is not finite or beyond ±9.2e9 s.
pub fn write_rrd(path: &Path, app_id: &str, log: &SeriesLog) -> Result<(), RecordError> {
    write_rrd_on(path, app_id, log, None)
}

/// [`write_rrd`] with the rows indexed on the sequence timeline `timeline` (row k at k)
/// instead of `sim_time` and `step`: for data that is not a time series, such as an
/// impedance against frequency (`log.times_s` then only counts the rows).
pub fn write_rrd_indexed(
    path: &Path,
    app_id: &str,
    log: &SeriesLog,
    timeline: &str,
) -> Result<(), RecordError> {
    write_rrd_on(path, app_id, log, Some(timeline))
}

fn write_rrd_on(
    path: &Path,
    app_id: &str,
    log: &SeriesLog,
    timeline: Option<&str>,
) -> Result<(), RecordError> {
    log.check_lengths()
        .map_err(|reason| RecordError::InvalidLog {
            path: path.to_owned(),
            reason,
        })?;
    if let Some(t) = log.times_s.iter().find(|t| !t.is_finite()) {
        return Err(RecordError::InvalidLog {
            path: path.to_owned(),
            reason: format!("sample time {t} s cannot be recorded"),
        });
    }
    let layout = RecordingLayout {
        series: log
            .series
            .iter()
            .map(|s| SeriesSpec {
                entity_path: s.entity_path.clone(),
                label: s.csv_column.clone(),
                rgba: None,
            })
            .collect(),
        sequence_timeline: timeline.map(str::to_string),
        expected_rows: Some(log.times_s.len()),
        ..Default::default()
    };
    let target = RrdTarget {
        file: Some(path.to_owned()),
        ..Default::default()
    };
    let mut stream = RrdStream::create(&target, app_id, app_id, &layout)?;
    let mut row = vec![0.0; log.series.len()];
    for (k, &t) in log.times_s.iter().enumerate() {
        for (v, s) in row.iter_mut().zip(&log.series) {
            *v = s.values[k];
        }
        stream.push(k as i64, t, &row, &[], &[])?;
    }
    // Events (safety verdicts, …) as text entries at the time they happened.
    for e in &log.events {
        let step = log.times_s.partition_point(|&t| t < e.t_s) as i64;
        stream.event(&e.entity_path, step, e.t_s, e.level, &e.text)?;
    }
    stream.finish().map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{entries, scratch_dir};
    use super::super::{read_rrd_scalars, Series};
    use super::*;

    fn sample_log(n: usize) -> SeriesLog {
        // k / 1000 is exact to the nanosecond, so these times survive the round trip bit
        // for bit.
        let times_s: Vec<f64> = (0..n).map(|k| k as f64 / 1000.0).collect();
        let series = vec![
            Series {
                entity_path: "joints/shoulder/q_rad".into(),
                csv_column: "shoulder_q_rad".into(),
                values: times_s.iter().map(|t| (3.0 * t).sin()).collect(),
            },
            Series {
                entity_path: "/joints/elbow/tau_nm".into(),
                csv_column: "elbow_tau_nm".into(),
                values: times_s.iter().map(|t| 1e-9 * t * t - 0.1).collect(),
            },
            Series {
                entity_path: "sva/omega1".into(),
                csv_column: "omega1_rad_s".into(),
                values: (0..n)
                    .map(|k| match k % 5 {
                        0 => f64::NAN,
                        1 => f64::INFINITY,
                        2 => -0.0,
                        3 => 5e-324,
                        _ => k as f64 * 1e300,
                    })
                    .collect(),
            },
        ];
        SeriesLog {
            times_s,
            series,
            events: Vec::new(),
        }
    }

    #[test]
    fn round_trip_is_exact() {
        let dir = scratch_dir("rrd");
        let log = sample_log(9000);
        let path = dir.join("new/sub/run.rrd");
        write_rrd(&path, "svasim-test", &log).unwrap();
        assert_eq!(entries(&dir.join("new/sub")), ["run.rrd"]);

        let back = read_rrd_scalars(&path).unwrap();
        let keys: Vec<&str> = back.keys().map(String::as_str).collect();
        assert_eq!(
            keys,
            [
                "/joints/elbow/tau_nm",
                "/joints/shoulder/q_rad",
                "/sva/omega1"
            ]
        );
        for s in &log.series {
            let rows = &back[&canonical_entity_path(&s.entity_path)];
            assert_eq!(rows.len(), log.times_s.len(), "{}", s.entity_path);
            for (k, &(t, v)) in rows.iter().enumerate() {
                assert_eq!(
                    t.to_bits(),
                    log.times_s[k].to_bits(),
                    "{} row {k}",
                    s.entity_path
                );
                assert_eq!(
                    v.to_bits(),
                    s.values[k].to_bits(),
                    "{} row {k}",
                    s.entity_path
                );
            }
        }

        // Rewriting replaces the file whole.
        let short = sample_log(3);
        write_rrd(&path, "svasim-test", &short).unwrap();
        let back = read_rrd_scalars(&path).unwrap();
        assert!(back.values().all(|rows| rows.len() == 3));
        assert_eq!(entries(&dir.join("new/sub")), ["run.rrd"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn times_are_rounded_to_nanoseconds() {
        let dir = scratch_dir("rrdtime");
        let times_s = vec![-1.5, 0.1 + 0.2, 1.234_567_890_4, 3600.0];
        let log = SeriesLog {
            events: Vec::new(),
            series: vec![Series {
                entity_path: "x".into(),
                csv_column: "x".into(),
                values: vec![1.0; times_s.len()],
            }],
            times_s,
        };
        let path = dir.join("t.rrd");
        write_rrd(&path, "svasim-test", &log).unwrap();
        let rows = &read_rrd_scalars(&path).unwrap()["/x"];
        let got: Vec<f64> = rows.iter().map(|r| r.0).collect();
        assert_eq!(got, [-1.5, 0.3, 1.234_567_89, 3600.0]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn empty_log_is_a_valid_recording() {
        let dir = scratch_dir("rrdempty");
        let path = dir.join("empty.rrd");
        write_rrd(&path, "svasim-test", &SeriesLog::default()).unwrap();
        assert!(read_rrd_scalars(&path).unwrap().is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn invalid_logs_are_rejected_before_touching_disk() {
        let dir = scratch_dir("rrdinvalid");
        let path = dir.join("missing/bad.rrd");
        let mut log = sample_log(4);
        let err = write_rrd(&path, "", &log).unwrap_err();
        assert!(matches!(err, RecordError::InvalidLog { .. }), "{err:?}");

        log.series[1].entity_path = "joints//q".into();
        let err = write_rrd(&path, "svasim-test", &log).unwrap_err();
        assert!(
            err.to_string().contains("bad entity path \"joints//q\""),
            "{err}"
        );

        log.series[1].entity_path = "/sva/omega1".into();
        let err = write_rrd(&path, "svasim-test", &log).unwrap_err();
        assert!(err.to_string().contains("used twice"), "{err}");

        let mut log = sample_log(4);
        log.times_s[2] = f64::NAN;
        let err = write_rrd(&path, "svasim-test", &log).unwrap_err();
        assert!(err.to_string().contains("sample time NaN s"), "{err}");
        assert!(entries(&dir).is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn reading_garbage_or_missing_files_is_an_error() {
        let dir = scratch_dir("rrdread");
        let missing = dir.join("missing.rrd");
        let err = read_rrd_scalars(&missing).unwrap_err();
        assert!(matches!(err, RecordError::Read { .. }), "{err:?}");
        assert!(err.to_string().contains(&missing.display().to_string()));

        let good = dir.join("good.rrd");
        write_rrd(&good, "svasim-test", &sample_log(2500)).unwrap();
        let bytes = std::fs::read(&good).unwrap();
        let cases = [
            ("empty.rrd", &b""[..]),
            ("byte.rrd", &b"x"[..]),
            ("text.rrd", &b"t_s,a\n0.0,1.0\n"[..]),
            ("truncated.rrd", &bytes[..bytes.len() / 2]),
            ("no_footer.rrd", &bytes[..bytes.len() - 1]),
        ];
        for (name, bytes) in cases {
            let path = dir.join(name);
            std::fs::write(&path, bytes).unwrap();
            let err = read_rrd_scalars(&path).unwrap_err();
            assert!(matches!(err, RecordError::Decode { .. }), "{name}: {err:?}");
            let msg = err.to_string();
            assert!(
                msg.contains(&path.display().to_string()) && !msg.contains('\n'),
                "{msg}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
