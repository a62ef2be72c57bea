//! Reading input files with a bound: only regular files (a FIFO with no writer would block,
//! a device such as `/dev/zero` never ends), and only up to a size given by the caller,
//! checked before reading and again while reading (the file may grow in between).

use std::io::Read;
use std::path::Path;

/// Most bytes of a scenario file read (the shipped ones are under 10 kB).
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;
/// Most bytes of a URDF read (the largest ROS descriptions are a few hundred kB).
pub const MAX_URDF_BYTES: u64 = 16 << 20;
/// Most bytes of a mesh drawn in a recording (each mesh is copied into the `.rrd`).
pub const MAX_MESH_BYTES: u64 = 256 << 20;
/// Most bytes of a CSV input read (a rig log, a profile, a calibration table); 1 GiB is
/// about 10 million rows of a 4-joint rig log.
pub const MAX_CSV_BYTES: u64 = 1 << 30;

/// Why a bounded read failed, as a reason for a one-line message.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// Not a regular file.
    #[error("not a regular file ({0}): only regular files are read")]
    NotRegular(&'static str),
    /// Larger than the bound.
    #[error("{size} bytes is over the {max}-byte bound for {what}")]
    TooLarge {
        /// The size seen (at least).
        size: u64,
        /// The bound.
        max: u64,
        /// What the file is (a URDF, a scenario, …).
        what: &'static str,
    },
    /// The operating system's error.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// Not UTF-8 text.
    #[error("not UTF-8 text")]
    NotText,
}

/// The kind of a non-regular file, for messages.
fn kind_name(ft: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "a FIFO";
        }
        if ft.is_char_device() {
            return "a character device";
        }
        if ft.is_block_device() {
            return "a block device";
        }
        if ft.is_socket() {
            return "a socket";
        }
    }
    if ft.is_dir() {
        "a folder"
    } else {
        "not a plain file"
    }
}

/// Checks that `path` is a regular file (symbolic links followed) of at most `max` bytes,
/// without opening it (so a FIFO is never opened, which would block).
pub fn check_regular(path: &Path, max: u64, what: &'static str) -> Result<u64, ReadError> {
    let meta = std::fs::metadata(path)?;
    if !meta.file_type().is_file() {
        return Err(ReadError::NotRegular(kind_name(meta.file_type())));
    }
    if meta.len() > max {
        return Err(ReadError::TooLarge {
            size: meta.len(),
            max,
            what,
        });
    }
    Ok(meta.len())
}

/// Reads `path` whole, as bytes: a regular file of at most `max` bytes.
pub fn read_bounded(path: &Path, max: u64, what: &'static str) -> Result<Vec<u8>, ReadError> {
    let len = check_regular(path, max, what)?;
    let file = std::fs::File::open(path)?;
    // Capped at what was seen, then grown: the size is the file's, not trusted further.
    let mut bytes = Vec::with_capacity(len.min(max) as usize);
    file.take(max + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(ReadError::TooLarge {
            size: bytes.len() as u64,
            max,
            what,
        });
    }
    Ok(bytes)
}

/// Reads `path` whole, as UTF-8 text: a regular file of at most `max` bytes.
pub fn read_text_bounded(path: &Path, max: u64, what: &'static str) -> Result<String, ReadError> {
    String::from_utf8(read_bounded(path, max, what)?).map_err(|_| ReadError::NotText)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_folders_and_large_files_are_refused_before_reading() {
        let e = read_text_bounded(Path::new("/dev/zero"), 1 << 20, "a test").unwrap_err();
        assert!(
            matches!(e, ReadError::NotRegular("a character device")),
            "{e}"
        );
        let e = read_text_bounded(Path::new("/"), 1 << 20, "a test").unwrap_err();
        assert!(matches!(e, ReadError::NotRegular("a folder")), "{e}");
        let dir = std::env::temp_dir().join(format!("svasim-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let big = dir.join("big.txt");
        std::fs::write(&big, vec![b'x'; 2000]).unwrap();
        let e = read_text_bounded(&big, 1999, "a test").unwrap_err();
        assert_eq!(
            e.to_string(),
            "2000 bytes is over the 1999-byte bound for a test"
        );
        assert_eq!(read_text_bounded(&big, 2000, "a test").unwrap().len(), 2000);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = std::env::temp_dir().join(format!("svasim-fifo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("f.toml");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: mkfifo with a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = read_text_bounded(&fifo, 1 << 20, "a test").unwrap_err();
        assert!(matches!(e, ReadError::NotRegular("a FIFO")), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
