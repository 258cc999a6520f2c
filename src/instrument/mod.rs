//! Stages of the grey-region instrument pipeline
//! (`chromaseg.instrument.segment`), each one native call that composes the
//! crate's kernels, so the Python layer validates the frame once and does
//! not glue dozens of calls per frame.
//!
//! * [`grow_candidates`]: seeded region growing of the ranked grey cores
//!   against background seeds on a reduced image, expansion to full
//!   resolution and hole filling.

mod grow;

pub use grow::{grow_candidates, GrowStage};
