//! Stages of the grey-region instrument pipeline
//! (`chromaseg.instrument.segment`), each one native call that composes the
//! crate's kernels, so the Python layer validates the frame once and does
//! not glue dozens of calls per frame.
//!
//! * [`grow_candidates`]: seeded region growing of the ranked grey cores
//!   against background seeds on a reduced image, expansion to full
//!   resolution and hole filling.
//! * [`line_candidates`]: Hough transform of a candidate's edge points,
//!   greedy peaks, robust refits cut to their [`longest_run`], and the
//!   pairs of lines that may bound the shaft.

mod grow;
mod lines;

pub use grow::{grow_candidates, GrowStage};
pub use lines::{line_candidates, longest_run, LineCandidates, PairParams, Segment};
