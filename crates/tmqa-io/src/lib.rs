//! The files of tmqa, below any mesh, image or study: how every output is written and how
//! every table is read, so that the crates above share one way of doing each.
//!
//! - Files are written atomically ([`atomic_write`]: a temporary sibling and a rename); the
//!   temporaries a killed writer leaves are found and removed by the next run
//!   ([`remove_stray_temporaries`]), and [`FileLock`] lets concurrent runs take turns at a
//!   file they share.
//! - [`table`] is the one CSV reader and writer (RFC 4180 fields, a header, columns found by
//!   name) of every table: the stimuli table, the scores table, the study's files.
//! - Large inputs are mapped rather than copied ([`mapped`]), in a process that opts in and
//!   so takes a file truncated under it as an error exit naming the file; freed memory is kept
//!   for the next allocation instead of being faulted in again ([`keep_freed_memory`]).
//! - [`shard`] splits a batch job into cost-balanced shards (array tasks of a scheduler) and
//!   checks and merges their output tables.
//!
//! # Examples
//!
//! A table with a field that needs quoting, written as CSV and read back unchanged, its
//! columns found by name.
//!
//! ```
//! use std::path::Path;
//! use tmqa_io::table::Table;
//!
//! let path = Path::new("scores.csv");
//! let mut table = Table::new(path, ["stimulus", "note", "score"]);
//! table.push(["bust_simpL5", "sharp, then \"soft\"", "0.25"]);
//! let csv = table.to_csv();
//! assert_eq!(csv, "stimulus,note,score\nbust_simpL5,\"sharp, then \"\"soft\"\"\",0.25\n");
//!
//! let read = Table::parse(path, &csv)?;
//! assert_eq!(read.rows, table.rows);
//! let score = read.column("score")?;
//! assert_eq!(read.number(0, score)?, 0.25);
//! # Ok::<(), tmqa_io::table::FormatError>(())
//! ```

mod file;
pub mod mapped;
mod memory;
pub mod shard;
pub mod table;

pub use file::{
    atomic_write, atomic_write_bytes, remove_stray_temporaries, temporary_sibling, FileError,
    FileLock,
};
pub use memory::keep_freed_memory;
