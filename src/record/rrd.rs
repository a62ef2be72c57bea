//! Rerun `.rrd` recordings of a [`SeriesLog`], and reading their scalars back.

use std::collections::{BTreeMap, HashSet};
use std::fs::File;
use std::io::{BufReader, Read as _, Seek as _, SeekFrom};
use std::path::Path;

use rerun::external::re_log_encoding::{Decodable as _, DecoderApp, StreamFooter};
use rerun::log::{Chunk, LogMsg};
use rerun::{
    ApplicationId, EntityPath, RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines,
    TimeColumn, TimelineName,
};

use super::{one_line, write_atomically, RecordError, SeriesLog};

/// Name of the duration timeline holding the simulated time of each sample.
pub const SIM_TIME: &str = "sim_time";
/// Name of the sequence timeline holding the sample index (0, 1, 2, …).
pub const STEP: &str = "step";

/// Rows per `send_columns` call: large enough that per-call overhead vanishes (logging row
/// by row costs ~85 µs per step), small enough that chunks stay cheap for the viewer.
const ROWS_PER_CHUNK: usize = 1000;

/// Largest |time| in seconds that fits rerun's timeline, which stores signed nanoseconds.
const MAX_ABS_TIME_S: f64 = i64::MAX as f64 / 1e9;

/// The canonical form rerun gives an entity path, as used for the keys of
/// [`read_rrd_scalars`]: a leading `/`, parts separated by single slashes, special
/// characters escaped (`joints/elbow/q` → `/joints/elbow/q`).
pub fn canonical_entity_path(path: &str) -> String {
    EntityPath::from(path).to_string()
}

/// Writes `log` as a Rerun recording, atomically.
///
/// Each series becomes one entity holding `Scalars`, one row per sample, on two timelines:
/// [`SIM_TIME`] (a duration; rerun stores it as whole nanoseconds, so times are rounded to
/// 1 ns) and [`STEP`] (the sample index). Each entity also gets a static `SeriesLines` whose
/// name is the series' `csv_column`, so the viewer labels the plot. Data is sent in columns
/// of [`ROWS_PER_CHUNK`] rows, not row by row.
///
/// Errors if `app_id` is empty, a series has not one value per sample time, an entity path
/// is malformed or used twice, or a time is not finite or beyond ±9.2e9 s.
pub fn write_rrd(path: &Path, app_id: &str, log: &SeriesLog) -> Result<(), RecordError> {
    let invalid = |reason: String| RecordError::InvalidLog {
        path: path.to_owned(),
        reason,
    };
    let app_id = ApplicationId::try_new(app_id).map_err(|err| invalid(err.to_string()))?;
    let entities = checked_entities(log).map_err(invalid)?;

    write_atomically(path, |tmp| {
        let rerun_error = |message: String| RecordError::Rerun {
            path: path.to_owned(),
            message,
        };
        record(tmp, app_id, log, &entities).map_err(rerun_error)?;
        check_footer(tmp).map_err(|reason| {
            rerun_error(format!(
                "the recording was not finished properly ({reason})"
            ))
        })
    })
}

/// Validates `log` for recording and parses its entity paths.
fn checked_entities(log: &SeriesLog) -> Result<Vec<EntityPath>, String> {
    log.check_lengths()?;
    if let Some(t) = log
        .times_s
        .iter()
        .find(|t| !t.is_finite() || t.abs() >= MAX_ABS_TIME_S)
    {
        return Err(format!("sample time {t} s cannot be recorded"));
    }
    let mut seen = HashSet::new();
    log.series
        .iter()
        .map(|s| {
            // Strict parsing: a forgiving parse would silently rewrite the path, and the
            // reader would then not find the series under the name it was logged as.
            let entity = EntityPath::parse_strict(&s.entity_path)
                .map_err(|err| format!("bad entity path {:?}: {}", s.entity_path, one_line(err)))?;
            if !seen.insert(entity.clone()) {
                return Err(format!("entity path {:?} is used twice", s.entity_path));
            }
            Ok(entity)
        })
        .collect()
}

/// Records `log` into a new file at `tmp` and returns once rerun has closed it.
fn record(
    tmp: &Path,
    app_id: ApplicationId,
    log: &SeriesLog,
    entities: &[EntityPath],
) -> Result<(), String> {
    // `enabled(true)`: the `RERUN=off` environment variable must not turn a requested
    // recording into an empty file.
    let rec: RecordingStream = RecordingStreamBuilder::new(app_id)
        .enabled(true)
        .save(tmp)
        .map_err(one_line)?;

    for (series, entity) in log.series.iter().zip(entities) {
        rec.log_static(
            entity.clone(),
            &SeriesLines::new().with_names([series.csv_column.as_str()]),
        )
        .map_err(one_line)?;
    }

    let n = log.times_s.len();
    let mut start = 0;
    while start < n {
        let end = (start + ROWS_PER_CHUNK).min(n);
        // Time columns hold their data behind `Arc`s, so cloning them per series is cheap.
        let sim_time = TimeColumn::new_duration_secs(SIM_TIME, log.times_s[start..end].to_vec());
        let step = TimeColumn::new_sequence(STEP, (start..end).map(|k| k as i64));
        for (series, entity) in log.series.iter().zip(entities) {
            let scalars = Scalars::new(series.values[start..end].iter().copied())
                .columns_of_unit_batches()
                .map_err(one_line)?;
            rec.send_columns(entity.clone(), [sim_time.clone(), step.clone()], scalars)
                .map_err(one_line)?;
        }
        start = end;
    }

    for e in &log.events {
        rec.set_duration_secs(SIM_TIME, e.t_s);
        rec.log(
            EntityPath::parse_strict(&e.entity_path)
                .map_err(|err| format!("bad event path {:?}: {}", e.entity_path, one_line(err)))?,
            &rerun::TextLog::new(e.text.as_str()).with_level(rerun::components::TextLogLevel::WARN),
        )
        .map_err(one_line)?;
    }

    rec.flush_blocking().map_err(one_line)?;
    // Dropping the last handle shuts down the batcher and the file writer thread, which
    // writes the footer; only then is the file complete.
    drop(rec);
    Ok(())
}

/// Checks that the file ends in rerun's stream footer. The writer thread only logs errors
/// it meets after the last flush (e.g. while writing the footer), so this is how a failure
/// there becomes an error instead of a truncated file under the final name.
fn check_footer(path: &Path) -> Result<(), String> {
    let mut file = File::open(path).map_err(one_line)?;
    let len = file.metadata().map_err(one_line)?.len();
    let size = StreamFooter::ENCODED_SIZE_BYTES;
    if len < size as u64 {
        return Err(format!("the file has only {len} bytes"));
    }
    let mut tail = vec![0; size];
    file.seek(SeekFrom::End(-(size as i64)))
        .and_then(|_| file.read_exact(&mut tail))
        .map_err(one_line)?;
    StreamFooter::from_rrd_bytes(&tail)
        .map(|_| ())
        .map_err(|err| format!("no stream footer: {}", one_line(err)))
}

/// Reads every `Scalars` row of a recording, with its [`SIM_TIME`] in seconds.
///
/// Decodes the file with rerun's own decoder and returns, per entity (keyed by
/// [`canonical_entity_path`]), the `(sim_time_s, value)` rows sorted by time (stably, so
/// rows at equal times keep their recorded order). The blueprint store, static data and
/// rows without a [`SIM_TIME`] are skipped. A file that does not end in rerun's stream
/// footer (truncated, or still being written) is an error rather than a short result. Times come back as `nanoseconds / 1e9`, i.e. the
/// written time rounded to 1 ns; values come back bit for bit, NaN included. A row holding
/// several scalars yields one entry per scalar.
pub fn read_rrd_scalars(path: &Path) -> Result<BTreeMap<String, Vec<(f64, f64)>>, RecordError> {
    let decode_error = |message: String| RecordError::Decode {
        path: path.to_owned(),
        message,
    };
    let file = File::open(path).map_err(|source| RecordError::Read {
        path: path.to_owned(),
        source,
    })?;
    // The decoder stops quietly at the end of its input even mid-message, so a truncated or
    // unfinished file would read as a shorter recording. Rerun writes the stream footer
    // last; requiring it turns such a file into an error.
    check_footer(path).map_err(|reason| decode_error(format!("incomplete file ({reason})")))?;

    let scalars = Scalars::descriptor_scalars().component;
    let sim_time = TimelineName::from_static_str(SIM_TIME);
    let mut out: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();

    for msg in DecoderApp::decode_lazy(BufReader::with_capacity(1 << 16, file)) {
        let msg = msg.map_err(one_line).map_err(decode_error)?;
        let LogMsg::ArrowMsg(store_id, arrow_msg) = msg else {
            continue;
        };
        if !store_id.is_recording() {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(&arrow_msg)
            .map_err(one_line)
            .map_err(decode_error)?;
        if chunk.is_static()
            || !chunk.components().contains_component(scalars)
            || !chunk.timelines().contains_key(&sim_time)
        {
            continue;
        }
        let rows = out.entry(chunk.entity_path().to_string()).or_default();
        // Both iterators skip the same null rows, so they stay aligned.
        let times = chunk.iter_component_indices(sim_time, scalars);
        let values = chunk.iter_slices::<f64>(scalars);
        for ((time, _row_id), batch) in times.zip(values) {
            let t = time.as_i64() as f64 / 1e9;
            rows.extend(batch.iter().map(|&v| (t, v)));
        }
    }

    for rows in out.values_mut() {
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{entries, scratch_dir};
    use super::super::Series;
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
        let log = sample_log(2500);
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
