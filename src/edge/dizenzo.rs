//! The Di Zenzo colour gradient, sheet J.1.
//!
//! Per channel `c`, Sobel derivatives (unnormalised, correlation, replicated
//! border):
//! `s = I(y−1) + 2·I(y) + I(y+1)` (column-wise), `c_x = s(x+1) − s(x−1)`;
//! `d = I(y+1) − I(y−1)`, `c_y = d(x−1) + 2·d(x) + d(x+1)`. The tensor is
//! `g_xx = Σ c_x²`, `g_yy = Σ c_y²`, `g_xy = Σ c_x·c_y` (channels in order),
//! its largest eigenvalue
//! `λ+ = ½·((g_xx + g_yy) + √(a² + b²))` with `a = g_xx − g_yy`, `b = 2·g_xy`,
//! the edge strength `√λ+` and the direction `θ = ½·atan2(b, a)` in
//! `(−π/2, π/2]`, the normal of the edge in the `(x = col, y = row)` frame
//! (the angle of a Hough line through the edge). Flat areas give 0 and 0.

use crate::error::{fmt_shape, Error, Result};
use crate::sample::{Real, Sample};
use ndarray::{Array2, ArrayView2, ArrayView3};

/// Edge strength and direction of a colour image.
#[derive(Clone, Debug, PartialEq)]
pub struct DiZenzo {
    /// `√λ+`, in the input's raw units (0–255 scale for `u8`).
    pub magnitude: Array2<f32>,
    /// `½·atan2(2 g_xy, g_xx − g_yy)` in `(−π/2, π/2]`, radians.
    pub direction: Array2<f32>,
}

/// Reusable row buffers of the tensor computation.
#[derive(Default)]
pub(crate) struct Scratch {
    s: Vec<f64>,
    d: Vec<f64>,
    gxx: Vec<f64>,
    gyy: Vec<f64>,
    gxy: Vec<f64>,
}

/// A validated, standard-layout image.
pub(crate) struct Source<'a, T> {
    pub data: &'a [T],
    pub h: usize,
    pub w: usize,
    pub c: usize,
}

impl<T: Sample> Source<'_, T> {
    /// The tensor components of row `r`, columns `x0..x1`, in `sc.gxx` etc.
    pub(crate) fn tensor_run(&self, r: usize, x0: usize, x1: usize, sc: &mut Scratch) {
        let (h, w, c) = (self.h, self.w, self.c);
        let n = x1 - x0;
        sc.s.resize(n + 2, 0.0);
        sc.d.resize(n + 2, 0.0);
        for g in [&mut sc.gxx, &mut sc.gyy, &mut sc.gxy] {
            g.clear();
            g.resize(n, 0.0);
        }
        let (ra, rb) = (r.saturating_sub(1), (r + 1).min(h - 1));
        let (top, mid, bot) = (ra * w * c, r * w * c, rb * w * c);
        for ch in 0..c {
            for k in 0..n + 2 {
                let x = (x0 + k).saturating_sub(1).min(w - 1);
                let i = x * c + ch;
                let t = self.data[top + i].to_f64();
                let m = self.data[mid + i].to_f64();
                let b = self.data[bot + i].to_f64();
                sc.s[k] = t + 2.0 * m + b;
                sc.d[k] = b - t;
            }
            let (s, d) = (&sc.s[..], &sc.d[..]);
            for i in 0..n {
                let gx = s[i + 2] - s[i];
                let gy = d[i] + 2.0 * d[i + 1] + d[i + 2];
                sc.gxx[i] += gx * gx;
                sc.gyy[i] += gy * gy;
                sc.gxy[i] += gx * gy;
            }
        }
    }

    /// Call `f(x0, gxx, gyy, gxy)` for every run of valid pixels of row `r`
    /// (the whole row without a mask).
    pub(crate) fn for_each_run(
        &self,
        r: usize,
        mask_row: Option<&[bool]>,
        sc: &mut Scratch,
        mut f: impl FnMut(usize, &[f64], &[f64], &[f64]),
    ) {
        let w = self.w;
        let mut run = |x0: usize, x1: usize, sc: &mut Scratch| {
            self.tensor_run(r, x0, x1, sc);
            f(x0, &sc.gxx, &sc.gyy, &sc.gxy);
        };
        match mask_row {
            None => run(0, w, sc),
            Some(m) => {
                let mut x = 0;
                while x < w {
                    if !m[x] {
                        x += 1;
                        continue;
                    }
                    let x0 = x;
                    while x < w && m[x] {
                        x += 1;
                    }
                    run(x0, x, sc);
                }
            }
        }
    }
}

/// Validate an image (and mask) for the edge kernels.
pub(crate) fn source<'a, T: Sample>(
    image: &'a ArrayView3<'a, T>,
    mask: Option<&'a ArrayView2<'a, bool>>,
) -> Result<(Source<'a, T>, Option<&'a [bool]>)> {
    let (h, w, c) = image.dim();
    if h == 0 || w == 0 || c == 0 {
        return Err(Error::Empty {
            what: "image",
            shape: fmt_shape(image.shape()),
        });
    }
    let data = image
        .as_slice()
        .ok_or_else(|| Error::Unsupported("image: expected a C-contiguous array".into()))?;
    crate::color::check_samples(data, "image", false)?;
    let mask = match mask {
        None => None,
        Some(m) => {
            if m.dim() != (h, w) {
                return Err(Error::Shape {
                    what: "mask",
                    expected: format!("({h}, {w}) to match the image"),
                    got: fmt_shape(m.shape()),
                });
            }
            Some(
                m.to_slice()
                    .ok_or_else(|| Error::Unsupported("mask: expected a C-contiguous array".into()))?,
            )
        }
    };
    Ok((Source { data, h, w, c }, mask))
}

/// `(√λ+, θ)` from the tensor components.
#[inline(always)]
pub(crate) fn strength_direction(gxx: f64, gyy: f64, gxy: f64) -> (f32, f32) {
    let a = gxx - gyy;
    let b = 2.0 * gxy;
    let r = (a * a + b * b).sqrt();
    let lam = 0.5 * ((gxx + gyy) + r);
    (lam.sqrt() as f32, 0.5 * Real::atan2(b as f32, a as f32))
}

/// Di Zenzo colour gradient of an image of any channel count.
///
/// # Arguments
/// * `image` — `(rows, cols, channels)`, C-contiguous, any [`Sample`] type
///   (floats must be finite; raw values are used, no rescaling).
/// * `mask` — optional `(rows, cols)`: compute only at its pixels (0 and 0
///   elsewhere); rows and runs outside it cost nothing, so a band of 20 %
///   of the frame costs about 20 %.
///
/// The magnitude is computed in `f64` and rounded to `f32` once; the
/// direction uses chromaseg's vectorisable `f32` arctangent (within
/// 3·10⁻⁷ rad of the correctly rounded value).
///
/// # Errors
/// [`Error::Empty`] for an image without pixels, [`Error::Shape`] for a
/// mask of another shape, [`Error::NonFinite`] for NaN / infinite samples,
/// [`Error::Unsupported`] for a non-contiguous view.
///
/// # Example
/// ```
/// use ndarray::Array3;
/// let mut img = Array3::<u8>::zeros((4, 4, 3));
/// for r in 0..4 { for c in 2..4 { img[[r, c, 0]] = 10; } }
/// let dz = chromaseg::edge::di_zenzo(img.view(), None).unwrap();
/// // Sobel x at a vertical step of 10 in one channel: 4 · 10 = 40.
/// assert_eq!(dz.magnitude[[1, 1]], 40.0);
/// assert_eq!(dz.direction[[1, 1]], 0.0); // normal along +x
/// assert_eq!(dz.magnitude[[1, 3]], 0.0);
/// ```
pub fn di_zenzo<T: Sample>(image: ArrayView3<'_, T>, mask: Option<ArrayView2<'_, bool>>) -> Result<DiZenzo> {
    let image = image.as_standard_layout();
    let image = image.view();
    let mask = mask.map(|m| m.as_standard_layout().to_owned());
    let mview = mask.as_ref().map(|m| m.view());
    let (src, mask) = source(&image, mview.as_ref())?;
    let (h, w) = (src.h, src.w);
    let mut mag = vec![0f32; h * w];
    let mut dir = vec![0f32; h * w];
    // The tensor costs ~10 ns per pixel and channel: a chunk of 16 384
    // pixels is ample work per claim.
    let rows = crate::parallel::rows_per_task(w);
    super::for_each_rows2(&mut mag, &mut dir, w, rows, |r0, m, d| {
        let mut sc = Scratch::default();
        for (k, (mrow, drow)) in m.chunks_mut(w).zip(d.chunks_mut(w)).enumerate() {
            let r = r0 + k;
            let mrow_mask = mask.map(|ms| &ms[r * w..(r + 1) * w]);
            src.for_each_run(r, mrow_mask, &mut sc, |x0, gxx, gyy, gxy| {
                for i in 0..gxx.len() {
                    let (s, t) = strength_direction(gxx[i], gyy[i], gxy[i]);
                    mrow[x0 + i] = s;
                    drow[x0 + i] = t;
                }
            });
        }
    });
    Ok(DiZenzo {
        magnitude: Array2::from_shape_vec((h, w), mag).expect("h × w"),
        direction: Array2::from_shape_vec((h, w), dir).expect("h × w"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;

    #[test]
    fn flat_is_zero_and_grey_matches_sobel_norm() {
        let img = Array3::<u8>::from_elem((5, 6, 2), 77);
        let dz = di_zenzo(img.view(), None).unwrap();
        assert!(dz.magnitude.iter().all(|&v| v == 0.0));
        assert!(dz.direction.iter().all(|&v| v == 0.0));
        // A horizontal step (rows 0-1 dark, 2-4 bright): normal along +y.
        let mut g = Array3::<u8>::zeros((5, 3, 1));
        for r in 2..5 {
            for c in 0..3 {
                g[[r, c, 0]] = 20;
            }
        }
        let dz = di_zenzo(g.view(), None).unwrap();
        assert_eq!(dz.magnitude[[1, 1]], 80.0);
        assert!((dz.direction[[1, 1]] - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    }

    #[test]
    fn mask_limits_the_work() {
        let mut img = Array3::<u8>::zeros((4, 4, 3));
        img[[1, 1, 2]] = 200;
        let full = di_zenzo(img.view(), None).unwrap();
        let mut m = Array2::from_elem((4, 4), false);
        m[[1, 2]] = true;
        m[[3, 0]] = true;
        let part = di_zenzo(img.view(), Some(m.view())).unwrap();
        for r in 0..4 {
            for c in 0..4 {
                let want = if m[[r, c]] { full.magnitude[[r, c]] } else { 0.0 };
                assert_eq!(part.magnitude[[r, c]], want);
            }
        }
    }
}
