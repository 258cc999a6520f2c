//! Per-pixel classes from per-region classes, with an optional colour table.

use crate::error::{fmt_shape, Error, Result};
use crate::parallel::for_each_dst_chunk;
use ndarray::{Array2, ArrayView2, ArrayView3};

/// A colour refinement: for each pixel, `table[class · levels³ + bin]`
/// replaces the region's class, where `bin = ((r >> s)·levels + (g >> s))·levels + (b >> s)`
/// with `levels = 2^(8 − s)`.
#[derive(Clone, Copy, Debug)]
pub struct ColorTable<'a> {
    /// The RGB image, `(rows, cols, 3)`.
    pub rgb: ArrayView3<'a, u8>,
    /// `2 · levels³` entries: the class of a pixel of each colour bin in
    /// regions of class 0, then in regions of class 1.
    pub table: &'a [bool],
    /// Right shift of each 8-bit sample (`levels = 2^(8 − shift)`).
    pub shift: u32,
}

/// The class of every pixel: `classes[labels[p]]`, read through `refine`
/// when given, and `false` where `roi` is false.
///
/// # Errors
/// Shapes that differ, a label without a class, a table of the wrong
/// length or a shift above 8.
///
/// # Examples
/// ```
/// use chromaseg::region::pixel_classes;
/// use ndarray::array;
/// let labels = array![[0u32, 1], [1, 1]];
/// let out = pixel_classes(labels.view(), &[true, false], None, None).unwrap();
/// assert_eq!(out, array![[true, false], [false, false]]);
/// ```
pub fn pixel_classes(
    labels: ArrayView2<'_, u32>,
    classes: &[bool],
    refine: Option<ColorTable<'_>>,
    roi: Option<ArrayView2<'_, bool>>,
) -> Result<Array2<bool>> {
    let (h, w) = labels.dim();
    if let Some(r) = &roi {
        if r.dim() != (h, w) {
            return Err(Error::param(
                "roi",
                format!(
                    "expected shape [{h}, {w}] to match the labels, got {}",
                    fmt_shape(r.shape())
                ),
            ));
        }
    }
    if let Some(t) = &refine {
        if t.shift > 8 {
            return Err(Error::param(
                "shift",
                format!("must be at most 8, got {}", t.shift),
            ));
        }
        if t.rgb.dim() != (h, w, 3) {
            return Err(Error::param(
                "rgb",
                format!(
                    "expected shape [{h}, {w}, 3] to match the labels, got {}",
                    fmt_shape(t.rgb.shape())
                ),
            ));
        }
        let levels = 1usize << (8 - t.shift);
        if t.table.len() != 2 * levels * levels * levels {
            return Err(Error::param(
                "table",
                format!(
                    "expected {} entries (2 x {levels}^3), got {}",
                    2 * levels.pow(3),
                    t.table.len()
                ),
            ));
        }
    }
    let lab = labels.as_standard_layout();
    let ls = lab.as_slice().expect("standard layout");
    if let Some(&m) = ls.iter().max() {
        if m as usize >= classes.len() {
            return Err(Error::param(
                "classes",
                format!("label {m} has no class ({} given)", classes.len()),
            ));
        }
    }
    let roi_std = roi.as_ref().map(|r| r.as_standard_layout());
    let rs = roi_std.as_ref().map(|r| r.as_slice().expect("standard layout"));
    let rgb_std = refine.as_ref().map(|t| t.rgb.as_standard_layout());
    let cs = rgb_std.as_ref().map(|r| r.as_slice().expect("standard layout"));
    let mut out = vec![false; h * w];
    for_each_dst_chunk(&mut out, w, w, |rows, d| {
        let base = rows.start * w;
        for (j, o) in d.iter_mut().enumerate() {
            let p = base + j;
            if rs.is_some_and(|r| !r[p]) {
                continue;
            }
            let c = classes[ls[p] as usize];
            *o = match (&refine, cs) {
                (Some(t), Some(px)) => {
                    let s = t.shift;
                    let bits = 8 - s;
                    let bin = (((px[3 * p] >> s) as usize) << (2 * bits))
                        | (((px[3 * p + 1] >> s) as usize) << bits)
                        | ((px[3 * p + 2] >> s) as usize);
                    t.table[((c as usize) << (3 * bits)) | bin]
                }
                _ => c,
            };
        }
    });
    Ok(Array2::from_shape_vec((h, w), out).expect("the length matches the shape"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{array, Array3};

    #[test]
    fn table_lookup_and_roi() {
        let labels = array![[0u32, 1, 1]];
        let mut rgb = Array3::<u8>::zeros((1, 3, 3));
        rgb[[0, 2, 0]] = 255; // red pixel in region 1
                              // shift 7: 2 levels, 8 bins per class; class-1 bins all true except pure red (bin 4).
        let mut table = vec![false; 16];
        for b in 0..8 {
            table[8 + b] = b != 4;
        }
        let t = ColorTable {
            rgb: rgb.view(),
            table: &table,
            shift: 7,
        };
        let roi = array![[true, true, true]];
        let out = pixel_classes(labels.view(), &[false, true], Some(t), Some(roi.view())).unwrap();
        assert_eq!(out, array![[false, true, false]]);
        let roi = array![[true, false, true]];
        let out = pixel_classes(labels.view(), &[true, true], None, Some(roi.view())).unwrap();
        assert_eq!(out, array![[true, false, true]]);
    }

    #[test]
    fn bad_input() {
        let labels = array![[0u32, 3]];
        assert!(pixel_classes(labels.view(), &[true, false], None, None).is_err());
        let rgb = Array3::<u8>::zeros((1, 2, 3));
        let t = ColorTable {
            rgb: rgb.view(),
            table: &[true; 10],
            shift: 7,
        };
        assert!(pixel_classes(array![[0u32, 0]].view(), &[true], Some(t), None).is_err());
    }
}
