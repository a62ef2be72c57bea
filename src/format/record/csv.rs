//! The one CSV dialect of svasim. Every table svasim writes goes through [`CsvWriter`]
//! (streamed row by row by [`CsvStream`], or whole by [`write_table`] and [`write_csv`]), and
//! every table it reads goes through [`read_csv`]. Both are the `csv` crate, configured here
//! once.
//!
//! # Writing
//! - Comma-separated; a header row first; every record ends in `\n`.
//! - A cell is quoted only when it has to be: when it holds a comma, a double quote, a line
//!   break (`\n` or `\r`) or a `#` (so that no row can look like a comment to a reader that
//!   skips `#` lines, [`read_csv`] included). Inside the quotes a quote is doubled
//!   (RFC 4180). Every other cell, every number included, is written bare.
//! - Numbers are written by [`CsvFloat`]: Rust's `{:?}` formatting of an `f64`, the shortest
//!   text that parses back to the identical `f64` (`0.001`, `1.0`, `-0.0`, `1e-7`, `1e16`;
//!   exponent form below 1e-4 and from 1e16 up), so a round trip through `str::parse::<f64>`,
//!   Python's `float` or NumPy is exact. Non-finite values are `NaN`, `inf` and `-inf`, which
//!   Rust, Python, NumPy and pandas all read back.
//! - An empty cell means "no value" (not applicable, not measured, no reference).
//! - Every file is written atomically, like every other output (see [`super`]).
//!
//! # Reading
//! [`read_csv`] reads that dialect and what people write by hand: a line whose first
//! non-blank character is `#` (outside a quoted cell) is a comment, blank lines are skipped,
//! whitespace around a cell is dropped, `\r\n` line ends and a leading UTF-8 byte-order mark
//! are accepted. Each record keeps the line of the file it starts on, so that errors can
//! name it.

use std::collections::HashSet;
use std::fmt;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use super::{write_atomically, write_error, write_new_file, RecordError, SeriesLog, TempFile};

/// Name of the time column, first in every table of a [`SeriesLog`].
const TIME_COLUMN: &str = "t_s";

/// Bytes the writer gathers before each write to its file.
const BUFFER: usize = 1 << 16;

/// The one float format of every CSV svasim writes (see the module documentation):
/// `{:?}`, the shortest text that parses back to the identical `f64`; `NaN`, `inf`, `-inf`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CsvFloat(pub f64);

impl fmt::Display for CsvFloat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.0)
    }
}

/// One cell of a [`CsvTable`].
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A number, written by [`CsvFloat`].
    Num(f64),
    /// Text, quoted when it needs to be (integers and booleans are text too: `3`, `true`).
    Text(String),
    /// No value: an empty cell.
    Empty,
}

impl From<f64> for Cell {
    fn from(v: f64) -> Self {
        Cell::Num(v)
    }
}

impl From<Option<f64>> for Cell {
    fn from(v: Option<f64>) -> Self {
        v.map_or(Cell::Empty, Cell::Num)
    }
}

impl From<&str> for Cell {
    fn from(s: &str) -> Self {
        Cell::Text(s.to_owned())
    }
}

impl From<String> for Cell {
    fn from(s: String) -> Self {
        Cell::Text(s)
    }
}

impl From<bool> for Cell {
    fn from(b: bool) -> Self {
        Cell::Text(b.to_string())
    }
}

impl From<usize> for Cell {
    fn from(n: usize) -> Self {
        Cell::Text(n.to_string())
    }
}

/// A CSV table held whole: a header and rows of cells, each row as long as the header.
/// Written atomically by [`write_table`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CsvTable {
    /// The column names.
    pub header: Vec<String>,
    /// The rows, in order.
    pub rows: Vec<Vec<Cell>>,
}

impl CsvTable {
    /// A table of text cells as read back from a CSV file (an empty string is an empty
    /// cell), under `header`.
    pub fn from_text_rows<'a>(
        header: Vec<String>,
        rows: impl IntoIterator<Item = &'a Vec<String>>,
    ) -> Self {
        let mut table = CsvTable::new(header);
        for r in rows {
            table.push(
                r.iter()
                    .map(|c| {
                        if c.is_empty() {
                            Cell::Empty
                        } else {
                            Cell::Text(c.clone())
                        }
                    })
                    .collect(),
            );
        }
        table
    }

    /// A table with these column names and no rows yet.
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        CsvTable {
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row (its length is checked when the table is written).
    pub fn push(&mut self, row: Vec<Cell>) {
        self.rows.push(row);
    }

    /// Why the table cannot be written: a column name used twice, or a row whose length
    /// is not the header's.
    fn check(&self) -> Result<(), String> {
        let refs: Vec<&str> = self.header.iter().map(String::as_str).collect();
        distinct(&refs, &[])?;
        match self.rows.iter().position(|r| r.len() != self.header.len()) {
            Some(k) => Err(format!(
                "row {} has {} cells for {} columns",
                k + 1,
                self.rows[k].len(),
                self.header.len()
            )),
            None => Ok(()),
        }
    }

    fn write_to<W: io::Write>(&self, w: &mut CsvWriter<W>) -> io::Result<()> {
        for h in &self.header {
            w.text(h)?;
        }
        w.end_row()?;
        for row in &self.rows {
            for c in row {
                w.cell(c)?;
            }
            w.end_row()?;
        }
        w.flush()
    }

    /// The table as CSV text, exactly as [`write_table`] writes it. Errors as
    /// [`write_table`] does, without a path.
    pub fn to_text(&self) -> Result<String, String> {
        self.check()?;
        let mut w = CsvWriter::new(Vec::new());
        self.write_to(&mut w).map_err(|e| e.to_string())?;
        let bytes = w.into_inner().map_err(|e| e.to_string())?;
        // Every cell came from a `str` or a formatted number.
        String::from_utf8(bytes).map_err(|e| e.to_string())
    }
}

/// Errors unless every name is distinct and none is in `reserved`.
fn distinct(names: &[&str], reserved: &[&str]) -> Result<(), String> {
    let mut seen: HashSet<&str> = reserved.iter().copied().collect();
    for c in names {
        if !seen.insert(c) {
            return Err(format!("CSV column {c:?} appears more than once"));
        }
    }
    Ok(())
}

/// Writes `table` atomically. Errors (naming `path`) if two columns share a name, since
/// readers would silently rename or drop one of them, or if a row is not as long as the
/// header.
pub fn write_table(path: &Path, table: &CsvTable) -> Result<(), RecordError> {
    table.check().map_err(|reason| RecordError::InvalidLog {
        path: path.to_owned(),
        reason,
    })?;
    write_atomically(path, |tmp| {
        write_new_file(path, tmp, |file| {
            let mut w = CsvWriter::new(file);
            table
                .write_to(&mut w)
                .map_err(|source| write_error(path, source))
        })
    })
}

/// The writer under every CSV svasim writes: the `csv` crate, configured for the dialect
/// of the module documentation, with a cell at a time and one float format.
pub struct CsvWriter<W: io::Write> {
    w: csv::Writer<W>,
    /// The text of the number being written, reused from cell to cell.
    number: String,
}

impl<W: io::Write> fmt::Debug for CsvWriter<W> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CsvWriter").finish_non_exhaustive()
    }
}

/// The `csv` crate's errors as I/O errors: writing can only fail in I/O, since the writer is
/// flexible and every cell is valid text (the callers check row lengths themselves).
fn io_error(e: csv::Error) -> io::Error {
    match e.into_kind() {
        csv::ErrorKind::Io(e) => e,
        other => io::Error::other(format!("{other:?}")),
    }
}

impl<W: io::Write> CsvWriter<W> {
    /// A writer onto `w`, which it buffers itself.
    pub fn new(w: W) -> Self {
        let w = csv::WriterBuilder::new()
            .buffer_capacity(BUFFER)
            .terminator(csv::Terminator::Any(b'\n'))
            .quote_style(csv::QuoteStyle::Necessary)
            .comment(Some(b'#'))
            .flexible(true)
            .from_writer(w);
        CsvWriter {
            w,
            number: String::with_capacity(32),
        }
    }

    /// Appends a text cell, quoted if it needs to be.
    pub fn text(&mut self, s: &str) -> io::Result<()> {
        self.w.write_field(s).map_err(io_error)
    }

    /// Appends a number cell, written by [`CsvFloat`].
    pub fn num(&mut self, v: f64) -> io::Result<()> {
        use std::fmt::Write as _;
        self.number.clear();
        // Writing to a `String` cannot fail.
        let _ = write!(self.number, "{}", CsvFloat(v));
        self.w.write_field(&self.number).map_err(io_error)
    }

    /// Appends an empty cell.
    pub fn empty(&mut self) -> io::Result<()> {
        self.w.write_field("").map_err(io_error)
    }

    /// Appends a cell of any kind.
    pub fn cell(&mut self, c: &Cell) -> io::Result<()> {
        match c {
            Cell::Num(v) => self.num(*v),
            Cell::Text(s) => self.text(s),
            Cell::Empty => self.empty(),
        }
    }

    /// Ends the current row.
    pub fn end_row(&mut self) -> io::Result<()> {
        self.w.write_record(None::<&[u8]>).map_err(io_error)
    }

    /// Writes what is buffered to the underlying writer and flushes it.
    pub fn flush(&mut self) -> io::Result<()> {
        self.w.flush()
    }

    /// Flushes and returns the underlying writer.
    pub fn into_inner(self) -> io::Result<W> {
        self.w.into_inner().map_err(|e| e.into_error())
    }
}

/// Writes `log` as a CSV table, atomically (see [`CsvStream`] for the columns).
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

/// A table of numbers written row by row (through [`CsvWriter`]) to a temporary file and
/// renamed over the target by [`CsvStream::finish`]; dropped unfinished, it leaves nothing
/// behind.
///
/// The header is `t_s,<column>...`, then one row per call to [`CsvStream::row`], in the
/// dialect of the module documentation.
#[derive(Debug)]
pub struct CsvStream {
    w: CsvWriter<fs::File>,
    columns: usize,
    tmp: TempFile,
}

impl CsvStream {
    /// Starts a table with these value columns (after `t_s`). Errors if two columns share a
    /// name (including `t_s`), since readers would silently rename or drop one of them.
    pub fn create(path: &Path, columns: &[&str]) -> Result<Self, RecordError> {
        distinct(columns, &[TIME_COLUMN]).map_err(|reason| RecordError::InvalidLog {
            path: path.to_owned(),
            reason,
        })?;
        let tmp = TempFile::new(path)?;
        // `create_new`: a stale or foreign file at the temporary name is never overwritten.
        let file = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp.tmp)
            .map_err(|source| write_error(path, source))?;
        let mut csv = CsvStream {
            w: CsvWriter::new(file),
            columns: columns.len(),
            tmp,
        };
        let header = (|| {
            csv.w.text(TIME_COLUMN)?;
            for c in columns {
                csv.w.text(c)?;
            }
            csv.w.end_row()
        })();
        header.map_err(|source| write_error(path, source))?;
        Ok(csv)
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
        let w = &mut self.w;
        let written = (|| {
            w.num(t_s)?;
            for &v in values {
                w.num(v)?;
            }
            w.end_row()
        })();
        written.map_err(|source| write_error(&self.tmp.target, source))
    }

    /// Flushes, syncs and renames the table over its target.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.w
            .flush()
            .map_err(|source| write_error(&self.tmp.target, source))?;
        self.tmp.commit()
    }
}

/// One record read by [`read_csv`]: its cells and the line of the file it starts on.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvRecord {
    line: usize,
    cells: csv::StringRecord,
}

impl CsvRecord {
    /// The line of the file the record starts on, from 1 (comments and blank lines count).
    pub fn line(&self) -> usize {
        self.line
    }

    /// The number of cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// Whether the record has no cells (never so for a record [`read_csv`] returns).
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Cell `i`, unquoted and trimmed.
    pub fn get(&self, i: usize) -> Option<&str> {
        self.cells.get(i)
    }

    /// The cells in order, unquoted and trimmed.
    pub fn iter(&self) -> impl Iterator<Item = &str> {
        self.cells.iter()
    }
}

/// Why a CSV file could not be read: the file, the line if the fault is on one, the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {}{reason}", path.display(), line.map_or(String::new(), |n| format!("line {n}: ")))]
pub struct CsvReadError {
    /// The file.
    pub path: PathBuf,
    /// The line (from 1), when the fault is on one.
    pub line: Option<usize>,
    /// What is wrong, on one line.
    pub reason: String,
}

/// Reads every record of the CSV file at `path` (the header is the first), in the dialect
/// of the module documentation. Records may differ in length; the caller checks.
pub fn read_csv(path: &Path) -> Result<Vec<CsvRecord>, CsvReadError> {
    let bytes =
        crate::util::files::read_bounded(path, crate::util::files::MAX_CSV_BYTES, "a CSV input")
            .map_err(|e| CsvReadError {
                path: path.to_owned(),
                line: None,
                reason: e.to_string(),
            })?;
    parse_csv(&bytes).map_err(|(line, reason)| CsvReadError {
        path: path.to_owned(),
        line,
        reason,
    })
}

/// [`read_csv`] on text in memory; errors are (line, reason).
fn parse_csv(bytes: &[u8]) -> Result<Vec<CsvRecord>, (Option<usize>, String)> {
    // The `csv` crate can skip comments and blank lines itself, but the positions it reports
    // are off after them, after a `\r\n` and after a line break inside quotes (rust-csv
    // issues #184 and #208). So they are dropped here, and the line each record starts on
    // is found by following the crate's own rules for where records start.
    let (kept, starts) = significant_lines(bytes);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(None)
        .from_reader(kept.as_slice());
    let mut records = Vec::new();
    let mut cells = csv::StringRecord::new();
    for k in 0.. {
        let line = starts.get(k).copied();
        match reader.read_record(&mut cells) {
            // A lone `\r` followed by blanks leaves a record of one blank cell: no data.
            Ok(true) if cells.len() == 1 && cells[0].is_empty() => {}
            Ok(true) => records.push(CsvRecord {
                line: line.unwrap_or(0),
                cells: cells.clone(),
            }),
            Ok(false) => break,
            Err(e) => {
                let reason = match e.kind() {
                    csv::ErrorKind::Utf8 { err, .. } => {
                        format!("cell {} is not valid UTF-8 text", err.field() + 1)
                    }
                    _ => super::one_line(&e),
                };
                return Err((line, reason));
            }
        }
    }
    Ok(records)
}

/// Where the `csv` crate's reader is, as it reads: at the start of a record or of a cell, in
/// a cell, in a quoted cell, or just after a quote in one.
#[derive(Clone, Copy, PartialEq)]
enum Scan {
    Record,
    Cell,
    Bare,
    Quoted,
    QuoteInQuoted,
}

impl Scan {
    /// The state after byte `b`, by the crate's rules at its defaults: a quote opens a quoted
    /// cell only at the start of a cell, a doubled quote inside one is a quote, and `\r`,
    /// `\n` or `\r\n` outside quotes end a record (several in a row end just one).
    fn next(self, b: u8) -> Scan {
        let end = b == b'\n' || b == b'\r';
        match self {
            Scan::Record if end => Scan::Record,
            Scan::Record | Scan::Cell => match b {
                b'"' => Scan::Quoted,
                b',' => Scan::Cell,
                _ if end => Scan::Record,
                _ => Scan::Bare,
            },
            Scan::Bare | Scan::QuoteInQuoted => match b {
                b'"' if self == Scan::QuoteInQuoted => Scan::Quoted,
                b',' => Scan::Cell,
                _ if end => Scan::Record,
                _ => Scan::Bare,
            },
            Scan::Quoted if b == b'"' => Scan::QuoteInQuoted,
            Scan::Quoted => Scan::Quoted,
        }
    }
}

/// The lines of `bytes` that are neither comments nor blank (outside quoted cells), each
/// ended by `\n`, and the line of the file on which each of their records starts.
fn significant_lines(bytes: &[u8]) -> (Vec<u8>, Vec<usize>) {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut kept = Vec::with_capacity(bytes.len() + 1);
    let mut starts = Vec::new();
    let mut scan = Scan::Record;
    for (i, line) in bytes.split(|&b| b == b'\n').enumerate() {
        if scan == Scan::Record {
            match line.iter().find(|b| !b.is_ascii_whitespace()) {
                None | Some(b'#') => continue,
                Some(_) => {}
            }
        }
        kept.extend_from_slice(line);
        kept.push(b'\n');
        for &b in line.iter().chain([&b'\n']) {
            let next = scan.next(b);
            if scan == Scan::Record && next != Scan::Record {
                starts.push(i + 1);
            }
            scan = next;
        }
    }
    (kept, starts)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{entries, scratch_dir};
    use super::super::Series;
    use super::*;

    /// Reads `text` with the `csv` crate's reader at its defaults (no trimming, no
    /// comments), the way another program would: an independent check of the writer.
    fn parse(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
        let mut r = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(text.as_bytes());
        let mut records = r.records().map(|r| r.unwrap());
        let header = records.next().unwrap().iter().map(str::to_owned).collect();
        let rows = records
            .map(|r| r.iter().map(|v| v.parse::<f64>().unwrap()).collect())
            .collect();
        (header, rows)
    }

    /// Values whose shortest text is awkward: exponents, subnormals, signed zero, the ends.
    const AWKWARD: [f64; 14] = [
        0.1,
        1.0 / 3.0,
        -0.0,
        1e-300,
        f64::MIN_POSITIVE,
        5e-324,
        f64::MAX,
        -123456.789e10,
        1e-5,
        1e-4,
        1e15,
        1e16,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];

    #[test]
    fn round_trip_is_exact() {
        let dir = scratch_dir("csv");
        let n = 2500;
        let times_s: Vec<f64> = (0..n).map(|k| k as f64 / 1000.0).collect();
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
                    values: (0..n).map(|k| AWKWARD[k % AWKWARD.len()]).collect(),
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
    fn random_bit_patterns_round_trip_through_text() {
        // SplitMix64, inline: every finite f64 bit pattern is equally likely.
        let mut s = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        };
        let values: Vec<f64> = (0..20_000)
            .map(|_| f64::from_bits(next()))
            .filter(|v| !v.is_nan())
            .collect();
        let mut t = CsvTable::new(["v"]);
        for &v in &values {
            t.push(vec![v.into()]);
        }
        let (_, rows) = parse(&t.to_text().unwrap());
        assert_eq!(rows.len(), values.len());
        for (row, v) in rows.iter().zip(&values) {
            assert_eq!(row[0].to_bits(), v.to_bits(), "{v:?}");
        }
    }

    #[test]
    fn nan_and_infinities_are_written_as_nan_inf_and_minus_inf() {
        let dir = scratch_dir("csvnan");
        let log = SeriesLog {
            events: Vec::new(),
            times_s: vec![0.0, 0.5],
            series: vec![Series {
                entity_path: "a".into(),
                csv_column: "a".into(),
                values: vec![f64::NAN, f64::INFINITY],
            }],
        };
        let path = dir.join("nan.csv");
        write_csv(&path, &log).unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "t_s,a\n0.0,NaN\n0.5,inf\n"
        );
        let mut t = CsvTable::new(["x"]);
        t.push(vec![f64::NEG_INFINITY.into()]);
        t.push(vec![(-f64::NAN).into()]);
        assert_eq!(t.to_text().unwrap(), "x\n-inf\nNaN\n");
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
        let mut t = CsvTable::new(["a", "b", "a"]);
        t.push(vec![1.0.into(), 2.0.into(), 3.0.into()]);
        let err = write_table(&dir.join("dup_table.csv"), &t).unwrap_err();
        assert!(
            err.to_string().contains("\"a\" appears more than once"),
            "{err}"
        );
        assert_eq!(entries(&dir), ["names.csv"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn text_cells_round_trip_through_the_csv_crate() {
        let texts = [
            "plain",
            "a,b",
            "say \"hi\"",
            "two\nlines",
            "cr\rhere",
            "#hash",
            " padded ",
            "",
            "ünïcödé",
        ];
        let mut t = CsvTable::new(texts);
        t.push(texts.iter().map(|&s| s.into()).collect());
        t.push(vec![
            Cell::Empty,
            1.5.into(),
            None.into(),
            Some(-2.0).into(),
            true.into(),
            7usize.into(),
            Cell::Num(1e-7),
            "x".into(),
            "y".into(),
        ]);
        let text = t.to_text().unwrap();
        let mut r = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(text.as_bytes());
        let got: Vec<Vec<String>> = r
            .records()
            .map(|r| r.unwrap().iter().map(str::to_owned).collect())
            .collect();
        assert_eq!(got[0], texts);
        assert_eq!(got[1], texts);
        assert_eq!(
            got[2],
            ["", "1.5", "", "-2.0", "true", "7", "1e-7", "x", "y"]
        );
        // Quoted exactly where needed, RFC 4180 style.
        assert!(text.starts_with(
            "plain,\"a,b\",\"say \"\"hi\"\"\",\"two\nlines\",\"cr\rhere\",\"#hash\", padded ,,ünïcödé\n"
        ));
    }

    #[test]
    fn bad_tables_are_errors_naming_the_file_and_leave_nothing() {
        let dir = scratch_dir("csvbad");
        let mut t = CsvTable::new(["a", "b"]);
        t.push(vec![1.0.into(), 2.0.into()]);
        t.push(vec![1.0.into()]);
        let path = dir.join("short.csv");
        let err = write_table(&path, &t).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains(&path.display().to_string()), "{msg}");
        assert!(msg.contains("row 2 has 1 cells for 2 columns"), "{msg}");
        assert!(entries(&dir).is_empty(), "{:?}", entries(&dir));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_reader_skips_comments_and_blank_lines_and_keeps_line_numbers() {
        let text = "\u{feff}# a rig, 2 kHz \"quoted\n\n  # indented comment\r\n\
                    t_s,\"x,\ny\" ,\"#z\"\r\n   \n0, 1 ,2\n# mid\n1,2,3\n\"4\",\"5\",\"two\n\n# not a comment\"\n6,7,8\n\
                    \"a\r\nb\",c\r\n9,9\rA,B";
        let records = parse_csv(text.as_bytes()).unwrap();
        let lines: Vec<usize> = records.iter().map(CsvRecord::line).collect();
        assert_eq!(lines, [4, 7, 9, 10, 13, 14, 16, 16]);
        let cells: Vec<Vec<&str>> = records.iter().map(|r| r.iter().collect()).collect();
        assert_eq!(cells[0], ["t_s", "x,\ny", "#z"]);
        assert_eq!(cells[1], ["0", "1", "2"]);
        assert_eq!(cells[3], ["4", "5", "two\n\n# not a comment"]);
        assert_eq!(cells[4], ["6", "7", "8"]);
        assert_eq!(cells[5], ["a\r\nb", "c"]);
        assert_eq!(cells[6], ["9", "9"]);
        assert_eq!(cells[7], ["A", "B"]);
    }

    #[test]
    fn the_reader_reads_back_what_the_writer_wrote() {
        let dir = scratch_dir("csvback");
        let path = dir.join("back.csv");
        let names = ["shoulder.q_rad", "say \"hi\", twice", "#x", "two\nlines"];
        let mut s = CsvStream::create(&path, &names).unwrap();
        for k in 0..5 {
            let v: Vec<f64> = AWKWARD[k..k + 4].to_vec();
            s.row(k as f64 * 0.1, &v).unwrap();
        }
        s.finish().unwrap();
        let records = read_csv(&path).unwrap();
        let header: Vec<&str> = records[0].iter().collect();
        assert_eq!(header[0], "t_s");
        assert_eq!(&header[1..], names);
        assert_eq!(records.len(), 6);
        for (k, r) in records[1..].iter().enumerate() {
            // The header spans lines 1 and 2.
            assert_eq!(r.line(), k + 3);
            let v: Vec<u64> = r
                .iter()
                .map(|c| c.parse::<f64>().unwrap().to_bits())
                .collect();
            let expected: Vec<u64> = std::iter::once(k as f64 * 0.1)
                .chain(AWKWARD[k..k + 4].iter().copied())
                .map(f64::to_bits)
                .collect();
            assert_eq!(v, expected);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn reader_errors_name_the_file_and_the_line() {
        let dir = scratch_dir("csvreaderr");
        let path = dir.join("latin1.csv");
        std::fs::write(&path, b"# comment\nt_s,a\n0,1\n\n0.5,\xe9\n").unwrap();
        let err = read_csv(&path).unwrap_err();
        assert_eq!(err.line, Some(5), "{err}");
        let msg = err.to_string();
        assert_eq!(
            msg,
            format!("{}: line 5: cell 2 is not valid UTF-8 text", path.display())
        );
        let missing = dir.join("missing.csv");
        let err = read_csv(&missing).unwrap_err();
        assert_eq!(err.line, None);
        assert!(err.to_string().starts_with(&missing.display().to_string()));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
