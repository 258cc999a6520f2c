//! Connected components of a boolean mask and minor-region removal.
//!
//! Unlike the other region kernels, component labels have a background:
//! `0` is every `false` pixel and the components are numbered `1..=n` in
//! raster order of their first pixel, exactly as `skimage.measure.label`
//! numbers them.
//!
//! The labelling is run based: each row is cut into runs of `true` pixels
//! (eight mask bytes at a time), runs that touch a run of the previous row
//! are united in a union–find forest whose root is always the run that
//! comes first in raster order, and one pass over the runs numbers the
//! roots and accumulates the area and bounding box of every component.
//! Only the final write of the label image touches every pixel again; it
//! runs in parallel row chunks. The result does not depend on the thread
//! count.

use crate::error::{fmt_shape, Error, Result};
use ndarray::{Array2, ArrayView2};

/// Pixel neighbourhood of the region kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Connectivity {
    /// Edge neighbours only (skimage `connectivity=1`).
    Four,
    /// Edge and corner neighbours (skimage `connectivity=2`).
    #[default]
    Eight,
}

/// The connected components of a mask.
#[derive(Clone, Debug, PartialEq)]
pub struct Components {
    /// `(rows, cols)` labels: 0 for background, `1..=n` for the components
    /// in raster order of their first pixel.
    pub labels: Array2<u32>,
    /// Number of components `n`.
    pub n: usize,
    /// Pixels per label, `n + 1` entries; entry 0 counts the background.
    pub area: Vec<u64>,
    /// `(min_row, min_col, max_row + 1, max_col + 1)` per label, `n + 1`
    /// entries; entry 0 bounds the background (all zeros when there is no
    /// background pixel).
    pub bbox: Vec<[u32; 4]>,
}

/// Runs of `true` pixels, row by row.
struct Runs {
    /// `(start, end)` columns, end exclusive, in raster order.
    runs: Vec<(u32, u32)>,
    /// `row_start[r]..row_start[r + 1]` are the runs of row `r`.
    row_start: Vec<usize>,
}

const ONES: u64 = 0x0101_0101_0101_0101;

/// The runs of `true` (or, with `invert`, `false`) pixels of every row of
/// an `h × w` mask given as bytes 0 / 1.
fn find_runs(m: &[u8], h: usize, w: usize, invert: bool) -> Runs {
    let mut runs = Vec::with_capacity(h * 4);
    let mut row_start = Vec::with_capacity(h + 1);
    // In the inverted mask, skip bytes equal to 1 (foreground) instead of 0.
    let (skip_word, fill_word, fg) = if invert { (ONES, 0, 0u8) } else { (0, ONES, 1u8) };
    let load = |row: &[u8], x: usize| u64::from_le_bytes(row[x..x + 8].try_into().expect("8 bytes"));
    for r in 0..h {
        row_start.push(runs.len());
        let row = &m[r * w..(r + 1) * w];
        let mut x = 0usize;
        loop {
            // Skip background.
            while x + 8 <= w {
                let d = load(row, x) ^ skip_word;
                if d == 0 {
                    x += 8;
                } else {
                    x += d.trailing_zeros() as usize / 8;
                    break;
                }
            }
            while x < w && row[x] != fg {
                x += 1;
            }
            if x >= w {
                break;
            }
            let s = x;
            while x + 8 <= w {
                let d = load(row, x) ^ fill_word;
                if d == 0 {
                    x += 8;
                } else {
                    x += d.trailing_zeros() as usize / 8;
                    break;
                }
            }
            while x < w && row[x] == fg {
                x += 1;
            }
            runs.push((s as u32, x as u32));
        }
    }
    row_start.push(runs.len());
    Runs { runs, row_start }
}

#[inline]
fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        let g = parent[p as usize];
        parent[i as usize] = g;
        i = g;
    }
    i
}

/// Union–find over the runs; the root of every set is its first run.
fn unite(r: &Runs, conn: Connectivity) -> Vec<u32> {
    let n = r.runs.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    // 8-connectivity: a run [s, e) touches [ps, pe) of the row above when
    // ps <= e and pe >= s; 4-connectivity needs ps < e and pe > s.
    let slack = u32::from(conn == Connectivity::Eight);
    for row in 1..r.row_start.len() - 1 {
        let (p0, p1) = (r.row_start[row - 1], r.row_start[row]);
        let c1 = r.row_start[row + 1];
        let mut j = p0;
        for i in p1..c1 {
            let (s, e) = r.runs[i];
            while j < p1 && r.runs[j].1 + slack <= s {
                j += 1;
            }
            let mut k = j;
            while k < p1 && r.runs[k].0 < e + slack {
                let a = find(&mut parent, i as u32);
                let b = find(&mut parent, k as u32);
                if a != b {
                    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                    parent[hi as usize] = lo;
                }
                k += 1;
            }
            // The last run touched may also touch the next run of this row.
            if k > j {
                j = k - 1;
            }
        }
    }
    parent
}

/// A mask's bytes (0 / 1) as a contiguous slice and its shape.
fn mask_bytes<'a>(mask: &'a ndarray::CowArray<'a, bool, ndarray::Ix2>) -> &'a [u8] {
    let s = mask.as_slice().expect("standard layout");
    // SAFETY: `bool` is one byte holding 0 or 1, a valid `u8`.
    unsafe { std::slice::from_raw_parts(s.as_ptr() as *const u8, s.len()) }
}

fn check_mask(mask: &ArrayView2<'_, bool>) -> Result<()> {
    let (h, w) = mask.dim();
    if h == 0 || w == 0 {
        return Err(Error::Empty {
            what: "mask",
            shape: fmt_shape(mask.shape()),
        });
    }
    super::check_labels_fit(h * w)
}

/// Label the connected components of a boolean mask.
///
/// # Arguments
/// * `mask` — `(rows, cols)`; `true` pixels form the components.
/// * `conn` — [`Connectivity::Four`] or [`Connectivity::Eight`].
///
/// The labels are those of `skimage.measure.label(mask, connectivity=1|2)`:
/// 0 for background and `1..=n` in raster order of each component's first
/// pixel. Area and bounding box of every label come from the same pass.
///
/// # Errors
/// [`Error::Empty`] for a mask without pixels, [`Error::LabelOverflow`]
/// beyond `u32::MAX` pixels.
///
/// # Example
/// ```
/// use ndarray::array;
/// use chromaseg::region::{label, Connectivity};
/// let m = array![[true, false, true], [false, true, false], [false, false, true]];
/// let c8 = label(m.view(), Connectivity::Eight).unwrap();
/// assert_eq!(c8.n, 1);
/// let c4 = label(m.view(), Connectivity::Four).unwrap();
/// assert_eq!(c4.labels, array![[1u32, 0, 2], [0, 3, 0], [0, 0, 4]]);
/// assert_eq!(c4.area, vec![5, 1, 1, 1, 1]);
/// assert_eq!(c4.bbox[4], [2, 2, 3, 3]);
/// ```
pub fn label(mask: ArrayView2<'_, bool>, conn: Connectivity) -> Result<Components> {
    check_mask(&mask)?;
    let (h, w) = mask.dim();
    let m = mask.as_standard_layout();
    let bytes = mask_bytes(&m);
    let runs = find_runs(bytes, h, w, false);
    let mut parent = unite(&runs, conn);
    // Number the roots in run order (raster order of first pixels) and
    // gather the statistics.
    let mut run_label = vec![0u32; runs.runs.len()];
    let mut n = 0u32;
    let mut area = vec![0u64];
    let mut bbox = vec![[0u32; 4]];
    let mut bg_area = 0u64;
    let mut bg_box = [u32::MAX, u32::MAX, 0, 0];
    for row in 0..h {
        let (r0, r1) = (runs.row_start[row], runs.row_start[row + 1]);
        let mut fg = 0u64;
        for i in r0..r1 {
            let root = find(&mut parent, i as u32) as usize;
            let l = if root == i {
                n += 1;
                area.push(0);
                bbox.push([row as u32, u32::MAX, 0, 0]);
                n
            } else {
                // The root is an earlier run, already numbered.
                run_label[root]
            };
            run_label[i] = l;
            let (s, e) = runs.runs[i];
            fg += (e - s) as u64;
            let (a, b) = (&mut area[l as usize], &mut bbox[l as usize]);
            *a += (e - s) as u64;
            b[1] = b[1].min(s);
            b[2] = row as u32 + 1;
            b[3] = b[3].max(e);
        }
        if fg < w as u64 {
            bg_area += w as u64 - fg;
            // First and last background columns of the row.
            let first = match runs.runs.get(r0) {
                Some(&(0, e)) if r1 > r0 => e,
                _ => 0,
            };
            let last = match r1.checked_sub(1).and_then(|k| runs.runs.get(k)) {
                Some(&(s, e)) if r1 > r0 && e as usize == w => s,
                _ => w as u32,
            };
            bg_box[0] = bg_box[0].min(row as u32);
            bg_box[1] = bg_box[1].min(first);
            bg_box[2] = row as u32 + 1;
            bg_box[3] = bg_box[3].max(last);
        }
    }
    area[0] = bg_area;
    if bg_area > 0 {
        bbox[0] = bg_box;
    }
    let labels = write_labels(&runs, &run_label, w);
    Ok(Components {
        labels: Array2::from_shape_vec((h, w), labels).expect("h × w"),
        n: n as usize,
        area,
        bbox,
    })
}

/// The label image from the runs and their labels, rows in parallel.
fn write_labels(runs: &Runs, run_label: &[u32], w: usize) -> Vec<u32> {
    let h = runs.row_start.len() - 1;
    let mut out = vec![0u32; h * w];
    let rows = crate::parallel::rows_per_task(w);
    crate::parallel::for_each_chunk_mut(&mut out, rows * w, |c, d| {
        let r0 = c * rows;
        for (k, line) in d.chunks_exact_mut(w).enumerate() {
            let row = r0 + k;
            for i in runs.row_start[row]..runs.row_start[row + 1] {
                let (s, e) = runs.runs[i];
                line[s as usize..e as usize].fill(run_label[i]);
            }
        }
    });
    out
}

/// The mask without the components (of `true` pixels, or with `holes` of
/// `false` pixels) of at most `max_size` pixels.
fn remove_small(
    mask: ArrayView2<'_, bool>,
    conn: Connectivity,
    max_size: u64,
    holes: bool,
) -> Result<Array2<bool>> {
    check_mask(&mask)?;
    let (h, w) = mask.dim();
    let m = mask.as_standard_layout();
    let bytes = mask_bytes(&m);
    let mut out: Vec<bool> = m.as_slice().expect("standard layout").to_vec();
    if max_size == 0 {
        return Ok(Array2::from_shape_vec((h, w), out).expect("h × w"));
    }
    let runs = find_runs(bytes, h, w, holes);
    let mut parent = unite(&runs, conn);
    let n = runs.runs.len();
    let mut area = vec![0u64; n];
    let mut root_of = vec![0u32; n];
    for i in 0..n {
        let root = find(&mut parent, i as u32);
        root_of[i] = root;
        let (s, e) = runs.runs[i];
        area[root as usize] += (e - s) as u64;
    }
    let rows = crate::parallel::rows_per_task(w);
    crate::parallel::for_each_chunk_mut(&mut out, rows * w, |c, d| {
        let r0 = c * rows;
        for (k, line) in d.chunks_exact_mut(w).enumerate() {
            let row = r0 + k;
            for i in runs.row_start[row]..runs.row_start[row + 1] {
                if area[root_of[i] as usize] <= max_size {
                    let (s, e) = runs.runs[i];
                    line[s as usize..e as usize].fill(holes);
                }
            }
        }
    });
    Ok(Array2::from_shape_vec((h, w), out).expect("h × w"))
}

/// Remove the connected components of `true` pixels with at most
/// `max_size` pixels (they become `false`).
///
/// This is `skimage.morphology.remove_small_objects(mask, max_size=...)`
/// of scikit-image 0.26 (inclusive: an object of exactly `max_size`
/// pixels is removed). The pre-0.26 `min_size = m` (strict: objects of
/// fewer than `m` pixels are removed) is `max_size = m − 1`.
///
/// # Errors
/// [`Error::Empty`] for a mask without pixels.
///
/// # Example
/// ```
/// use ndarray::array;
/// use chromaseg::region::{remove_small_objects, Connectivity};
/// let m = array![[true, false, false], [false, false, true], [false, false, true]];
/// let out = remove_small_objects(m.view(), Connectivity::Eight, 1).unwrap();
/// assert_eq!(out, array![[false, false, false], [false, false, true], [false, false, true]]);
/// ```
pub fn remove_small_objects(
    mask: ArrayView2<'_, bool>,
    conn: Connectivity,
    max_size: u64,
) -> Result<Array2<bool>> {
    remove_small(mask, conn, max_size, false)
}

/// Fill the connected components of `false` pixels ("holes") with at most
/// `max_size` pixels (they become `true`).
///
/// This is `skimage.morphology.remove_small_holes(mask, max_size=...)` of
/// scikit-image 0.26: the complement of [`remove_small_objects`] on the
/// complement, so background components touching the image border count
/// as holes too. `conn` is the connectivity of the background.
///
/// # Errors
/// [`Error::Empty`] for a mask without pixels.
///
/// # Example
/// ```
/// use ndarray::array;
/// use chromaseg::region::{remove_small_holes, Connectivity};
/// let m = array![[true, true, true], [true, false, true], [true, true, true]];
/// let out = remove_small_holes(m.view(), Connectivity::Four, 1).unwrap();
/// assert!(out.iter().all(|&v| v));
/// ```
pub fn remove_small_holes(
    mask: ArrayView2<'_, bool>,
    conn: Connectivity,
    max_size: u64,
) -> Result<Array2<bool>> {
    remove_small(mask, conn, max_size, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Flood-fill labelling in raster order of seeds: the definition.
    fn brute(m: &Array2<bool>, conn: Connectivity) -> Array2<u32> {
        let (h, w) = m.dim();
        let mut out = Array2::<u32>::zeros((h, w));
        let mut n = 0;
        for y in 0..h {
            for x in 0..w {
                if m[[y, x]] && out[[y, x]] == 0 {
                    n += 1;
                    let mut stack = vec![(y, x)];
                    out[[y, x]] = n;
                    while let Some((cy, cx)) = stack.pop() {
                        for dy in -1i64..=1 {
                            for dx in -1i64..=1 {
                                if (dy == 0 && dx == 0) || (conn == Connectivity::Four && dy != 0 && dx != 0)
                                {
                                    continue;
                                }
                                let (ny, nx) = (cy as i64 + dy, cx as i64 + dx);
                                if ny < 0 || nx < 0 || ny >= h as i64 || nx >= w as i64 {
                                    continue;
                                }
                                let (ny, nx) = (ny as usize, nx as usize);
                                if m[[ny, nx]] && out[[ny, nx]] == 0 {
                                    out[[ny, nx]] = n;
                                    stack.push((ny, nx));
                                }
                            }
                        }
                    }
                }
            }
        }
        out
    }

    #[test]
    fn matches_flood_fill_on_random_masks() {
        let mut s = 12345u64;
        for (h, w, p) in [
            (1, 1, 50),
            (1, 37, 50),
            (23, 1, 50),
            (31, 45, 40),
            (64, 70, 60),
            (17, 19, 90),
        ] {
            for _ in 0..5 {
                let m = Array2::from_shape_fn((h, w), |_| {
                    s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((s >> 33) % 100) < p
                });
                for conn in [Connectivity::Four, Connectivity::Eight] {
                    let c = label(m.view(), conn).unwrap();
                    let b = brute(&m, conn);
                    assert_eq!(c.labels, b);
                    assert_eq!(c.n as u32, b.iter().copied().max().unwrap_or(0));
                    for l in 0..=c.n {
                        let area = b.iter().filter(|&&v| v as usize == l).count() as u64;
                        assert_eq!(c.area[l], area);
                    }
                }
            }
        }
    }
}
