//! Stages of the grey-region instrument pipeline
//! (`chromaseg.instrument.segment`), each one native call that composes the
//! crate's kernels, so the Python layer validates the frame once and does
//! not glue dozens of calls per frame.
//!
//! * [`field_of_view`]: the view of the optic (dark surround removed) eroded
//!   by the margin.
//! * [`level_candidates`]: the grey components at one threshold after
//!   minor-region removal, with their border ratio, area, elongation and
//!   contour contrast.
//! * [`grow_candidates`]: seeded region growing of the ranked grey cores
//!   against background seeds on a reduced image, expansion to full
//!   resolution and hole filling.
//! * [`line_candidates`]: Hough transform of a candidate's edge points,
//!   greedy peaks, robust refits cut to their [`longest_run`], and the
//!   pairs of lines that may bound the shaft.

mod candidates;
mod grow;
mod lines;
mod view;

pub use candidates::{level_candidates, LevelCandidates, LevelParams};
pub use grow::{grow_candidates, GrowStage};
pub use lines::{line_candidates, longest_run, LineCandidates, PairParams, Segment};
pub use view::field_of_view;
