//! TRC (Motion Analysis / OpenSim) marker files: reading from bytes and writing.
//!
//! The reader takes the files labs really have — tabs or spaces, CRLF or LF,
//! blank fields or NaN (in any case, space-padded) for missing markers,
//! trailing tabs, rows cut short, header counts that disagree with the rows,
//! duplicate names, a misplaced or missing `X1 Y1 Z1` row — and reports what
//! was odd as warnings. The writer produces the five-line header layout that
//! OpenSim reads, tab-separated, with blank fields for missing samples.

mod read;
mod scan;
mod write;

pub use read::{Parser, ReadOptions, SummaryParser, TrcFile, TrcSummary, read, summarize};
pub use write::{WriteOptions, write};
