//! CSV tables of a [`SeriesLog`].

use std::collections::HashSet;
use std::fs;
use std::io::{self, Write as _};
use std::path::Path;

use super::{write_error, RecordError, SeriesLog, TempFile};

/// Name of the time column, first in every table.
const TIME_COLUMN: &str = "t_s";

/// Writes `log` as a CSV table, atomically (see [`CsvStream`] for the format).
///
/// Errors if a series has not one value per sample time, or if two columns share a name
/// (including `t_s`), since readers would silently rename or drop one of them.
pub fn write_csv(path: &Path, log: &SeriesLog) -> Result<(), RecordError> {
    log.check_lengths()
        .map_err(|reason| RecordError::InvalidLog {
            path: path.to_owned(),
            reason,
        })?;
    let columns: Vec<&str> = log.series.iter().map(|s| s.csv_column.as_str()).collect();
    let mut csv = CsvStream::create(path, &columns)?;
    let mut row = vec![0.0; log.series.len()];
    for (k, &t) in log.times_s.iter().enumerate() {
        for (v, s) in row.iter_mut().zip(&log.series) {
            *v = s.values[k];
        }
        csv.row(t, &row)?;
    }
    csv.finish()
}

/// A CSV table written row by row to a temporary file and renamed over the target by
/// [`CsvStream::finish`]; dropped unfinished, it leaves nothing behind.
///
/// The header is `t_s,<column>...`, then one line per row, `\n`-terminated. Numbers are
/// written with Rust's `{:?}` float formatting: the shortest text that parses back to the
/// identical `f64` (`0.001`, `1.0`, `1e-7`, `-0.0`), so a round trip through
/// `str::parse::<f64>` (or Python's `float`) is exact. Non-finite values are written as
/// `NaN`, `inf` and `-inf`, which Rust, Python, NumPy and pandas all read back.
/// A column name containing a comma, quote or line break is quoted (RFC 4180).
#[derive(Debug)]
pub struct CsvStream {
    w: io::BufWriter<fs::File>,
    columns: usize,
    tmp: TempFile,
}

impl CsvStream {
    /// Starts a table with these value columns (after `t_s`). Errors if two columns share a
    /// name (including `t_s`), since readers would silently rename or drop one of them.
    pub fn create(path: &Path, columns: &[&str]) -> Result<Self, RecordError> {
        let mut seen = HashSet::from([TIME_COLUMN]);
        for c in columns {
            if !seen.insert(c) {
                return Err(RecordError::InvalidLog {
                    path: path.to_owned(),
                    reason: format!("CSV column {c:?} appears more than once"),
                });
            }
        }
        let tmp = TempFile::new(path)?;
        // `create_new`: a stale or foreign file at the temporary name is never overwritten.
        let file = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp.tmp)
            .map_err(|source| write_error(path, source))?;
        let mut csv = CsvStream {
            w: io::BufWriter::with_capacity(1 << 16, file),
            columns: columns.len(),
            tmp,
        };
        let mut header = TIME_COLUMN.to_string();
        for c in columns {
            header.push(',');
            header.push_str(&quoted(c));
        }
        header.push('\n');
        csv.write(header.as_bytes())?;
        Ok(csv)
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), RecordError> {
        self.w
            .write_all(bytes)
            .map_err(|source| write_error(&self.tmp.target, source))
    }

    /// Appends one row: the time and one value per column.
    pub fn row(&mut self, t_s: f64, values: &[f64]) -> Result<(), RecordError> {
        if values.len() != self.columns {
            return Err(RecordError::InvalidLog {
                path: self.tmp.target.clone(),
                reason: format!(
                    "a row has {} values for {} columns",
                    values.len(),
                    self.columns
                ),
            });
        }
        let io = |source| write_error(&self.tmp.target, source);
        write!(self.w, "{t_s:?}").map_err(io)?;
        for v in values {
            write!(self.w, ",{v:?}").map_err(io)?;
        }
        self.w.write_all(b"\n").map_err(io)
    }

    /// Flushes, syncs and renames the table over its target.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.w
            .flush()
            .map_err(|source| write_error(&self.tmp.target, source))?;
        self.tmp.commit()
    }
}

/// Quotes a header field only when CSV requires it, so ordinary names stay readable.
fn quoted(name: &str) -> std::borrow::Cow<'_, str> {
    if name.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", name.replace('"', "\"\"")).into()
    } else {
        name.into()
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{entries, scratch_dir};
    use super::super::Series;
    use super::*;

    fn parse(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
        let mut lines = text.lines();
        let header = lines
            .next()
            .unwrap()
            .split(',')
            .map(str::to_owned)
            .collect();
        let rows = lines
            .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
            .collect();
        (header, rows)
    }

    #[test]
    fn round_trip_is_exact() {
        let dir = scratch_dir("csv");
        let n = 2500;
        let times_s: Vec<f64> = (0..n).map(|k| k as f64 / 1000.0).collect();
        let awkward = [
            0.1,
            1.0 / 3.0,
            -0.0,
            1e-300,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -123456.789e10,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let log = SeriesLog {
            events: Vec::new(),
            times_s: times_s.clone(),
            series: vec![
                Series {
                    entity_path: "joints/q".into(),
                    csv_column: "q_rad".into(),
                    values: times_s.iter().map(|t| (7.0 * t).sin()).collect(),
                },
                Series {
                    entity_path: "joints/tau".into(),
                    csv_column: "tau_nm".into(),
                    values: (0..n).map(|k| awkward[k % awkward.len()]).collect(),
                },
            ],
        };
        let path = dir.join("out/run.csv");
        write_csv(&path, &log).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.starts_with("t_s,q_rad,tau_nm\n0.0,0.0,0.1\n"),
            "{}",
            &text[..40]
        );
        assert!(text.ends_with('\n'));
        let (header, rows) = parse(&text);
        assert_eq!(header, ["t_s", "q_rad", "tau_nm"]);
        assert_eq!(rows.len(), n);
        for (k, row) in rows.iter().enumerate() {
            assert_eq!(row.len(), 3);
            assert_eq!(row[0].to_bits(), log.times_s[k].to_bits(), "row {k}");
            for (j, s) in log.series.iter().enumerate() {
                assert_eq!(row[j + 1].to_bits(), s.values[k].to_bits(), "row {k}");
            }
        }
        assert_eq!(entries(&dir.join("out")), ["run.csv"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn nan_is_written_as_nan() {
        let dir = scratch_dir("csvnan");
        let log = SeriesLog {
            events: Vec::new(),
            times_s: vec![0.0, 0.5],
            series: vec![Series {
                entity_path: "a".into(),
                csv_column: "a".into(),
                values: vec![f64::NAN, 2.5],
            }],
        };
        let path = dir.join("nan.csv");
        write_csv(&path, &log).unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "t_s,a\n0.0,NaN\n0.5,2.5\n"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn awkward_names_are_quoted_and_duplicates_rejected() {
        let dir = scratch_dir("csvnames");
        let mut log = SeriesLog {
            events: Vec::new(),
            times_s: vec![0.0],
            series: vec![Series {
                entity_path: "a".into(),
                csv_column: "say \"hi\", twice".into(),
                values: vec![1.0],
            }],
        };
        let path = dir.join("names.csv");
        write_csv(&path, &log).unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "t_s,\"say \"\"hi\"\", twice\"\n0.0,1.0\n"
        );
        log.series[0].csv_column = "t_s".into();
        let err = write_csv(&dir.join("dup.csv"), &log).unwrap_err();
        assert!(
            err.to_string().contains("\"t_s\" appears more than once"),
            "{err}"
        );
        assert_eq!(entries(&dir), ["names.csv"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
