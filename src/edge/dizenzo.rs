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

/// A validated, standard-layout image.
pub(crate) struct Source<'a, T> {
    pub data: &'a [T],
    pub h: usize,
    pub w: usize,
    pub c: usize,
}

/// Row buffers of one chunk: three deinterleaved, replicate-padded input
/// rows (`[channel][w + 2]`, row `q` in slot `q % 3`), the Sobel
/// intermediates and the tensor of the current run.
struct Rows<F> {
    planes: [Vec<F>; 3],
    loaded: [usize; 3],
    s: Vec<F>,
    d: Vec<F>,
    acc: [Vec<F>; 3],
    out: [Vec<f64>; 3],
}

/// Call `$body(args)`, through its AVX2 build `$avx2(args)` when the CPU
/// has AVX2. Both builds do the same IEEE operations in the same order
/// (no reduction, no fused multiply-add), so results are bit-identical;
/// AVX2 only widens the vectors (4 × f64 / 8 × f32 instead of 2 / 4).
macro_rules! dispatch {
    ($body:ident, $avx2:ident($($arg:expr),*)) => {{
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above).
                unsafe { $avx2($($arg),*) }
            } else {
                $body($($arg),*)
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            $body($($arg),*)
        }
    }};
}
pub(crate) use dispatch;

/// `s = top + 2·mid + bot`, `d = bot − top` (column-wise Sobel parts).
#[inline(always)]
fn sd_body<F: Real>(top: &[F], mid: &[F], bot: &[F], s: &mut [F], d: &mut [F]) {
    let two = F::ONE + F::ONE;
    for (((s, d), (&t, &m)), &bo) in s.iter_mut().zip(d.iter_mut()).zip(top.iter().zip(mid)).zip(bot) {
        *s = t + two * m + bo;
        *d = bo - t;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sd_avx2<F: Real>(top: &[F], mid: &[F], bot: &[F], s: &mut [F], d: &mut [F]) {
    sd_body(top, mid, bot, s, d)
}

/// `c_x = s(x+1) − s(x−1)`, `c_y = d(x−1) + 2·d(x) + d(x+1)`, accumulated
/// into the tensor (`s`, `d` have two more entries than the tensor rows).
#[inline(always)]
fn sobel_body<F: Real>(s: &[F], d: &[F], gxx: &mut [F], gyy: &mut [F], gxy: &mut [F]) {
    let n = gxx.len();
    let two = F::ONE + F::ONE;
    // Exact-length slices zipped: no bounds checks, the loop vectorises.
    let (s0, s2) = (&s[..n], &s[2..n + 2]);
    let (d0, d1, d2) = (&d[..n], &d[1..n + 1], &d[2..n + 2]);
    let sobel = s0.iter().zip(s2).zip(d0.iter().zip(d1).zip(d2));
    let acc = gxx.iter_mut().zip(gyy.iter_mut()).zip(gxy.iter_mut());
    for (((xx, yy), xy), ((&sa, &sb), ((&da, &db), &dc))) in acc.zip(sobel) {
        let gx = sb - sa;
        let gy = da + two * db + dc;
        *xx = *xx + gx * gx;
        *yy = *yy + gy * gy;
        *xy = *xy + gx * gy;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sobel_avx2<F: Real>(s: &[F], d: &[F], gxx: &mut [F], gyy: &mut [F], gxy: &mut [F]) {
    sobel_body(s, d, gxx, gyy, gxy)
}

/// Strength and direction of a run.
#[inline(always)]
fn finish_body(gxx: &[f64], gyy: &[f64], gxy: &[f64], mag: &mut [f32], dir: &mut [f32]) {
    for ((mo, dout), ((&xx, &yy), &xy)) in mag
        .iter_mut()
        .zip(dir.iter_mut())
        .zip(gxx.iter().zip(gyy).zip(gxy))
    {
        let (s, t) = strength_direction(xx, yy, xy);
        *mo = s;
        *dout = t;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn finish_avx2(gxx: &[f64], gyy: &[f64], gxy: &[f64], mag: &mut [f32], dir: &mut [f32]) {
    finish_body(gxx, gyy, gxy, mag, dir)
}

impl<T: Sample> Source<'_, T> {
    /// Call `f(r, x0, gxx, gyy, gxy)` for every run of valid pixels of the
    /// rows `r0..r1` (the whole row without a mask), the tensor components
    /// of columns `x0..x0 + len` in `f64`.
    ///
    /// Derivatives and tensor are accumulated in `f32` for `u8` images of
    /// at most 16 channels (every value is an integer below 2²⁴, so this is
    /// exact), in `f64` otherwise.
    pub(crate) fn for_each_run(
        &self,
        r0: usize,
        r1: usize,
        mask: Option<&[bool]>,
        f: impl FnMut(usize, usize, &[f64], &[f64], &[f64]),
    ) {
        if T::INTEGER && T::FULL == 255.0 && self.c <= 16 {
            self.runs_in::<f32>(r0, r1, mask, f)
        } else {
            self.runs_in::<f64>(r0, r1, mask, f)
        }
    }

    fn runs_in<F: Real>(
        &self,
        r0: usize,
        r1: usize,
        mask: Option<&[bool]>,
        mut f: impl FnMut(usize, usize, &[f64], &[f64], &[f64]),
    ) {
        let (h, w, c) = (self.h, self.w, self.c);
        let pw = w + 2;
        let mut b = Rows::<F> {
            planes: [
                vec![F::ZERO; c * pw],
                vec![F::ZERO; c * pw],
                vec![F::ZERO; c * pw],
            ],
            loaded: [usize::MAX; 3],
            s: Vec::with_capacity(pw),
            d: Vec::with_capacity(pw),
            acc: [
                Vec::with_capacity(w),
                Vec::with_capacity(w),
                Vec::with_capacity(w),
            ],
            out: [
                Vec::with_capacity(w),
                Vec::with_capacity(w),
                Vec::with_capacity(w),
            ],
        };
        // Runs of valid pixels of the rows r0 − 2 ..= r1 + 1 (None: all).
        let q0 = r0.saturating_sub(2);
        let runs: Option<Vec<Vec<(usize, usize)>>> = mask.map(|m| {
            (q0..(r1 + 2).min(h))
                .map(|q| {
                    let mut v = Vec::new();
                    mask_runs(&m[q * w..(q + 1) * w], &mut v);
                    v
                })
                .collect()
        });
        let full = [(0usize, w)];
        for r in r0..r1 {
            let row_runs: &[(usize, usize)] = match &runs {
                None => &full,
                Some(rs) => &rs[r - q0],
            };
            if row_runs.is_empty() {
                continue;
            }
            let (ra, rb) = (r.saturating_sub(1), (r + 1).min(h - 1));
            for q in [ra, r, rb] {
                if b.loaded[q % 3] != q {
                    // The columns any output row next to q needs: the valid
                    // spans of rows q − 1 ..= q + 1, widened by one.
                    let (x0, x1) = match &runs {
                        None => (0, w),
                        Some(rs) => {
                            let (mut lo, mut hi) = (w, 0);
                            for qq in q.saturating_sub(1)..(q + 2).min(h) {
                                if let (Some(a), Some(z)) = (rs[qq - q0].first(), rs[qq - q0].last()) {
                                    lo = lo.min(a.0);
                                    hi = hi.max(z.1);
                                }
                            }
                            (lo.saturating_sub(1), (hi + 1).min(w))
                        }
                    };
                    self.load(q, x0, x1.max(x0), &mut b.planes[q % 3]);
                    b.loaded[q % 3] = q;
                }
            }
            for &(x0, x1) in row_runs {
                self.run(&mut b, ra, r, rb, x0, x1, &mut f);
            }
        }
    }

    /// Deinterleave columns `x0..x1` of row `q` into `[channel][w + 2]`
    /// (padded index `x + 1`), replicating the image ends.
    fn load<F: Real>(&self, q: usize, x0: usize, x1: usize, plane: &mut [F]) {
        let (w, c) = (self.w, self.c);
        let pw = w + 2;
        let row = &self.data[(q * w + x0) * c..(q * w + x1) * c];
        if c == 1 {
            for (o, &v) in plane[x0 + 1..x1 + 1].iter_mut().zip(row) {
                *o = F::from_sample(v);
            }
        } else if c == 3 {
            let (p0, rest) = plane.split_at_mut(pw);
            let (p1, p2) = rest.split_at_mut(pw);
            let dst = p0[x0 + 1..x1 + 1]
                .iter_mut()
                .zip(p1[x0 + 1..x1 + 1].iter_mut())
                .zip(p2[x0 + 1..x1 + 1].iter_mut());
            for (((a, b), cc), px) in dst.zip(row.chunks_exact(3)) {
                *a = F::from_sample(px[0]);
                *b = F::from_sample(px[1]);
                *cc = F::from_sample(px[2]);
            }
        } else {
            for (x, px) in row.chunks_exact(c).enumerate() {
                for (ch, &v) in px.iter().enumerate() {
                    plane[ch * pw + x0 + x + 1] = F::from_sample(v);
                }
            }
        }
        for ch in 0..c {
            if x0 == 0 {
                plane[ch * pw] = plane[ch * pw + 1];
            }
            if x1 == w {
                plane[ch * pw + w + 1] = plane[ch * pw + w];
            }
        }
    }

    /// The tensor of columns `x0..x1` of row `r` (neighbour rows `ra`,
    /// `rb`), handed to `f` in `f64`.
    #[allow(clippy::too_many_arguments)]
    fn run<F: Real>(
        &self,
        b: &mut Rows<F>,
        ra: usize,
        r: usize,
        rb: usize,
        x0: usize,
        x1: usize,
        f: &mut impl FnMut(usize, usize, &[f64], &[f64], &[f64]),
    ) {
        let pw = self.w + 2;
        let n = x1 - x0;
        for a in b.acc.iter_mut() {
            a.clear();
            a.resize(n, F::ZERO);
        }
        b.s.resize(n + 2, F::ZERO);
        b.d.resize(n + 2, F::ZERO);
        for ch in 0..self.c {
            // Padded columns x0 .. x1 + 2 are image columns x0 − 1 .. x1 + 1.
            let span = ch * pw + x0..ch * pw + x1 + 2;
            let top = &b.planes[ra % 3][span.clone()];
            let mid = &b.planes[r % 3][span.clone()];
            let bot = &b.planes[rb % 3][span];
            dispatch!(sd_body, sd_avx2(top, mid, bot, &mut b.s, &mut b.d));
            let [gxx, gyy, gxy] = &mut b.acc;
            dispatch!(
                sobel_body,
                sobel_avx2(&b.s[..n + 2], &b.d[..n + 2], gxx, gyy, gxy)
            );
        }
        for (o, a) in b.out.iter_mut().zip(&b.acc) {
            o.clear();
            o.extend(a.iter().map(|v| v.to_f64()));
        }
        f(r, x0, &b.out[0], &b.out[1], &b.out[2]);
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

/// The runs `[x0, x1)` of `true` in a mask row, skipping eight pixels at a
/// time through all-false / all-true words.
pub(crate) fn mask_runs(m: &[bool], out: &mut Vec<(usize, usize)>) {
    // SAFETY: `bool` has the size and alignment of `u8`, and every `bool`
    // is a valid `u8` (0 or 1).
    let bytes: &[u8] = unsafe { std::slice::from_raw_parts(m.as_ptr().cast::<u8>(), m.len()) };
    let word = |x: usize| u64::from_ne_bytes(bytes[x..x + 8].try_into().expect("8 bytes"));
    const ALL: u64 = 0x0101_0101_0101_0101;
    out.clear();
    let w = m.len();
    let mut x = 0;
    while x < w {
        while x + 8 <= w && word(x) == 0 {
            x += 8;
        }
        while x < w && !m[x] {
            x += 1;
        }
        if x >= w {
            break;
        }
        let x0 = x;
        while x + 8 <= w && word(x) == ALL {
            x += 8;
        }
        while x < w && m[x] {
            x += 1;
        }
        out.push((x0, x));
    }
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
        let r1 = r0 + m.len() / w;
        src.for_each_run(r0, r1, mask, |r, x0, gxx, gyy, gxy| {
            let o = (r - r0) * w + x0;
            let (mo, dout) = (&mut m[o..o + gxx.len()], &mut d[o..o + gxx.len()]);
            dispatch!(finish_body, finish_avx2(gxx, gyy, gxy, mo, dout));
        });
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
