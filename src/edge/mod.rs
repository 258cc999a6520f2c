//! Colour edges and straight lines, sheet J: the Di Zenzo colour gradient
//! (J.1), colour Canny (non-maximum suppression along the Di Zenzo direction
//! and hysteresis), the standard Hough transform for lines with optional
//! oriented voting and scikit-image's peak picking (J.2), and robust total
//! least-squares line fitting with Hough-line refinement (J.3).
//!
//! ## Coordinates
//! Images are `(rows, cols)`; `x` is the column and `y` the row (pointing
//! down), origin at the top-left pixel centre. A line is
//! `ρ = x·cos θ + y·sin θ` (scikit-image's `hough_line` convention), so `θ`
//! increases clockwise on screen. Point lists are `(row, col)` pairs.

mod canny;
mod dizenzo;
mod hough;
mod linefit;

pub use canny::{color_canny, CannyParams};
pub use dizenzo::{di_zenzo, DiZenzo};
pub use hough::{
    hough_line, hough_line_peaks, hough_line_points, hough_size, HoughAngles, HoughPeaks, HoughVoting,
};
pub use linefit::{fit_line, refine_line, FitParams, LineFit, Loss, RefinedLine};

use std::sync::Mutex;

/// Apply `f(first_row, a_rows, b_rows)` to matching row chunks of two
/// row-major `(h, w)` outputs, in parallel (chunks depend only on `w`).
pub(crate) fn for_each_rows2<A: Send, B: Send>(
    a: &mut [A],
    b: &mut [B],
    w: usize,
    rows: usize,
    f: impl Fn(usize, &mut [A], &mut [B]) + Sync,
) {
    if w == 0 {
        return;
    }
    let len = rows.max(1) * w;
    let chunks: Vec<Mutex<(&mut [A], &mut [B])>> =
        a.chunks_mut(len).zip(b.chunks_mut(len)).map(Mutex::new).collect();
    crate::parallel::for_each_index(chunks.len(), |i| {
        let mut g = chunks[i].lock().unwrap_or_else(|e| e.into_inner());
        let (ca, cb) = &mut *g;
        f(i * rows.max(1), ca, cb)
    });
}
