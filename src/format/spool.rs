//! Rows of numbers written once and read back once, in order, kept out of memory: the
//! buffer a command needs when it must go over a run's samples a second time (the
//! comparison's combined recording, workprec's reference trajectory) without holding them.
//!
//! A file spool lives in a hidden file of the output folder that is unlinked as soon as it
//! is opened: the rows stay reachable through the open handle, and nothing is left in the
//! folder however the process ends (success, an error, a second Ctrl-C, SIGKILL). Where a
//! platform cannot remove an open file, the file is removed when the spool is dropped. An
//! in-memory spool has the same interface, for a library caller that wants no file.

use std::fs::{File, OpenOptions};
use std::io::{BufReader, BufWriter, Read as _, Seek as _, SeekFrom, Write as _};
use std::path::{Path, PathBuf};

/// A spool's failure, naming its file.
#[derive(Debug, thiserror::Error)]
pub enum SpoolError {
    /// The file could not be created, written or read.
    #[error("{}: cannot {action}: {source}", path.display())]
    Io {
        /// The spool's file.
        path: PathBuf,
        /// What was being done: "create", "write", "read".
        action: &'static str,
        /// The cause.
        source: std::io::Error,
    },
    /// Written after [`Spool::rewind`], or read before it.
    #[error("{}: {what}", path.display())]
    Misuse {
        /// The spool's file (or `(memory)`).
        path: PathBuf,
        /// What was done out of order.
        what: &'static str,
    },
}

enum Store {
    File {
        unlinked: bool,
        writer: Option<BufWriter<File>>,
        reader: Option<BufReader<File>>,
    },
    Memory {
        values: Vec<f64>,
        cursor: usize,
        rewound: bool,
    },
}

/// Rows of a time and `width` values, appended with [`Spool::row`], then after
/// [`Spool::rewind`] read from the first with [`Spool::next`].
pub struct Spool {
    path: PathBuf,
    width: usize,
    rows: usize,
    read: usize,
    store: Store,
}

impl Spool {
    /// A spool in the hidden file `.<name>.spool-<pid>` of `dir`, unlinked at once. Never
    /// overwrites a file of that name that is not its own.
    pub fn create(dir: &Path, name: &str, width: usize) -> Result<Self, SpoolError> {
        let path = dir.join(format!(".{name}.spool-{}", std::process::id()));
        let file = OpenOptions::new()
            .write(true)
            .read(true)
            .create_new(true)
            .open(&path)
            .map_err(|source| SpoolError::Io {
                path: path.clone(),
                action: "create",
                source,
            })?;
        let unlinked = std::fs::remove_file(&path).is_ok();
        Ok(Spool {
            path,
            width,
            rows: 0,
            read: 0,
            store: Store::File {
                unlinked,
                writer: Some(BufWriter::new(file)),
                reader: None,
            },
        })
    }

    /// A spool held in memory (it grows with its rows).
    pub fn in_memory(width: usize) -> Self {
        Spool {
            path: PathBuf::from("(memory)"),
            width,
            rows: 0,
            read: 0,
            store: Store::Memory {
                values: Vec::new(),
                cursor: 0,
                rewound: false,
            },
        }
    }

    /// Values per row (besides its time).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows written.
    pub fn rows(&self) -> usize {
        self.rows
    }

    fn misuse(&self, what: &'static str) -> SpoolError {
        SpoolError::Misuse {
            path: self.path.clone(),
            what,
        }
    }

    /// Appends a row: `t_s`, then the first `width` of `values` (zeros for any missing).
    pub fn row(&mut self, t_s: f64, values: &[f64]) -> Result<(), SpoolError> {
        let width = self.width;
        let cells = std::iter::once(t_s).chain((0..width).map(|i| *values.get(i).unwrap_or(&0.0)));
        match &mut self.store {
            Store::File {
                writer: Some(w), ..
            } => {
                let io = (|| {
                    for v in cells {
                        w.write_all(&v.to_le_bytes())?;
                    }
                    std::io::Result::Ok(())
                })();
                io.map_err(|source| SpoolError::Io {
                    path: self.path.clone(),
                    action: "write",
                    source,
                })?;
            }
            Store::Memory {
                values,
                rewound: false,
                ..
            } => values.extend(cells),
            _ => return Err(self.misuse("written after rewind")),
        }
        self.rows += 1;
        Ok(())
    }

    /// Ends writing, or starts reading over: the rows are then read from the first.
    pub fn rewind(&mut self) -> Result<(), SpoolError> {
        let io = |path: &Path, source| SpoolError::Io {
            path: path.to_owned(),
            action: "read",
            source,
        };
        match &mut self.store {
            Store::File { writer, reader, .. } => match (writer.take(), reader.as_mut()) {
                (Some(w), _) => {
                    let file = w
                        .into_inner()
                        .map_err(|e| e.into_error())
                        .and_then(|mut f| f.seek(SeekFrom::Start(0)).map(|_| f))
                        .map_err(|source| io(&self.path, source))?;
                    *reader = Some(BufReader::new(file));
                }
                // `BufReader::seek` drops what it had buffered.
                (None, Some(r)) => {
                    r.seek(SeekFrom::Start(0))
                        .map_err(|source| io(&self.path, source))?;
                }
                (None, None) => {}
            },
            Store::Memory {
                rewound, cursor, ..
            } => {
                *rewound = true;
                *cursor = 0;
            }
        }
        self.read = 0;
        Ok(())
    }

    /// The next row's time, its values into `out` (the first `width` of it); `None` after
    /// the last row.
    pub fn next(&mut self, out: &mut [f64]) -> Result<Option<f64>, SpoolError> {
        if self.read == self.rows {
            return Ok(None);
        }
        let width = self.width;
        let t = match &mut self.store {
            Store::File {
                reader: Some(r), ..
            } => {
                let mut num = || -> std::io::Result<f64> {
                    let mut b = [0u8; 8];
                    r.read_exact(&mut b)?;
                    Ok(f64::from_le_bytes(b))
                };
                let io = (|| {
                    let t = num()?;
                    for i in 0..width {
                        let v = num()?;
                        if let Some(o) = out.get_mut(i) {
                            *o = v;
                        }
                    }
                    std::io::Result::Ok(t)
                })();
                io.map_err(|source| SpoolError::Io {
                    path: self.path.clone(),
                    action: "read",
                    source,
                })?
            }
            Store::Memory {
                values,
                cursor,
                rewound: true,
            } => {
                let row = &values[*cursor..*cursor + width + 1];
                *cursor += width + 1;
                for (o, v) in out.iter_mut().zip(&row[1..]) {
                    *o = *v;
                }
                row[0]
            }
            _ => return Err(self.misuse("read before rewind")),
        };
        self.read += 1;
        Ok(Some(t))
    }
}

impl Drop for Spool {
    fn drop(&mut self) {
        if let Store::File {
            unlinked: false, ..
        } = self.store
        {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip(mut s: Spool) {
        for k in 0..1000 {
            let v = [k as f64, -(k as f64) * 0.5, f64::MIN_POSITIVE * k as f64];
            s.row(k as f64 * 1e-3, &v).unwrap();
        }
        assert!(s.next(&mut [0.0; 3]).is_err(), "read before rewind");
        s.rewind().unwrap();
        assert!(s.row(0.0, &[]).is_err(), "written after rewind");
        let mut out = [0.0; 3];
        for k in 0..1000 {
            let t = s.next(&mut out).unwrap().unwrap();
            assert_eq!(t, k as f64 * 1e-3);
            assert_eq!(
                out,
                [k as f64, -(k as f64) * 0.5, f64::MIN_POSITIVE * k as f64]
            );
        }
        assert_eq!(s.next(&mut out).unwrap(), None);
        assert_eq!(s.rows(), 1000);
        // Read over from the first row, part way through.
        s.rewind().unwrap();
        s.next(&mut out).unwrap();
        s.rewind().unwrap();
        for k in 0..1000 {
            assert_eq!(s.next(&mut out).unwrap(), Some(k as f64 * 1e-3));
        }
        assert_eq!(out[0], 999.0);
    }

    #[test]
    fn rows_come_back_bit_for_bit_and_in_order() {
        round_trip(Spool::in_memory(3));
        let dir = std::env::temp_dir().join(format!("svasim-spool-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        round_trip(Spool::create(&dir, "t", 3).unwrap());
        // Unlinked as soon as it was opened: the folder is empty while the spool is in use.
        let s = Spool::create(&dir, "u", 1).unwrap();
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        drop(s);
        std::fs::remove_dir(&dir).unwrap();
    }
}
