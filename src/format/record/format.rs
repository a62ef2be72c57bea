//! The recording's format facts shared by its writer and reader: timeline names, chunk
//! sizes, and the check that a finished file ends in rerun's stream footer.

use std::fs::File;
use std::io::{Read as _, Seek as _, SeekFrom};
use std::path::Path;

use rerun::external::re_log_encoding::{Decodable as _, StreamFooter};

use super::one_line;

/// Name of the duration timeline holding the simulated time of each sample.
pub const SIM_TIME: &str = "sim_time";
/// Name of the sequence timeline holding the step index of each sample (0, n, 2n, … when
/// logging every n-th step).
pub const STEP: &str = "step";

/// Rows per chunk (one `Chunk` per entity, sent together): rerun's encoder spends about
/// 100 µs on every chunk whatever its size (it re-parses each chunk's schema and indexes it
/// for the footer), so at 4096 rows the chunk overhead was a quarter of its time on the
/// 4-joint arm, and row-by-row logging cost 85 µs per step. 16384 rows of that arm buffer
/// about 6 MB, which is all a run holds however long it is; rerun's writer keeps a few kB of
/// index per chunk until it writes the footer.
pub(super) const ROWS_PER_CHUNK: usize = 16384;

/// The smallest chunk sent before the end of a run of known length (see
/// `RrdStream::chunk_is_due`): below this the chunk overhead outweighs the wait it saves.
pub(super) const TAIL_ROWS: usize = 512;

/// Near the end of a run of known length, a chunk is sent once it is this many times larger
/// than what is still to come.
pub(super) const TAIL_RATIO: usize = 4;

/// Checks that the file ends in rerun's stream footer. The writer thread only logs errors
/// it meets after the last flush (e.g. while writing the footer), so this is how a failure
/// there becomes an error instead of a truncated file under the final name.
pub(super) fn check_footer(path: &Path) -> Result<(), String> {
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
