//! Lee's sigma filter (Lee, CVGIP 24(2), 1983), sheet E.
//!
//! For each pixel `p` and channel, `S(p)` is the set of pixels `q` of the
//! `(2w+1) × (2w+1)` window around `p` (truncated at the image border, no
//! padding) with `|I(q) − I(p)| ≤ Δ`, `Δ = range_factor · σ`; `S(p)` always
//! contains `p`. When `|S(p)| ≥ min_fraction · |W(p)|` (or `|S(p)| − 1 ≥
//! min_count` when a count is given), the output is the mean over `S(p)`;
//! otherwise the fallback applies: keep `I(p)` (the grey-regions paper) or
//! take the mean of the in-image 8-neighbours (Lee's spot-noise rule).
//!
//! 8-bit images use sliding column histograms (Huang 1979; Perreault &
//! Hébert 2007): the cost per pixel is O(256 + Δ), independent of `w`.
//! Other sample types use the direct O(w²) loop. `σ` is on the 8-bit scale
//! for every sample type.

use crate::error::{fmt_shape, Error, Result};
use crate::sample::Sample;
use ndarray::{Array3, ArrayView3};

mod direct;

/// What a pixel with too few in-range neighbours becomes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SigmaFallback {
    /// Keep the pixel (the grey-regions paper).
    #[default]
    Keep,
    /// The mean of its in-image 8-neighbours, the centre excluded (Lee's
    /// spot-noise rule; WhiteboxTools' `LeeSigmaFilter`).
    NeighbourMean,
}

/// Parameters of [`sigma_filter`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SigmaParams {
    /// Half window `w`: the window is `(2w+1) × (2w+1)` (default 6, the
    /// paper's 13 × 13).
    pub half_window: usize,
    /// Noise standard deviation σ on the 8-bit scale (default 8).
    pub sigma: f64,
    /// Δ = `range_factor` · σ (default 2: Lee's two-sigma range).
    pub range_factor: f64,
    /// Smallest fraction of the (truncated) window that must be in range,
    /// the centre included (default 0.09, see the sheet's decisions).
    pub min_fraction: f64,
    /// If set, the rule is instead "at least this many in-range pixels
    /// besides the centre" (Lee's K).
    pub min_count: Option<usize>,
    /// See [`SigmaFallback`].
    pub fallback: SigmaFallback,
    /// Passes of the filter (default 1).
    pub iterations: usize,
}

impl Default for SigmaParams {
    fn default() -> Self {
        SigmaParams {
            half_window: 6,
            sigma: 8.0,
            range_factor: 2.0,
            min_fraction: 0.09,
            min_count: None,
            fallback: SigmaFallback::Keep,
            iterations: 1,
        }
    }
}

/// Whether `n` in-range pixels (centre included) out of a window of `win`
/// pixels are enough.
#[inline]
fn enough(p: &SigmaParams, n: u64, win: u64) -> bool {
    match p.min_count {
        Some(k) => n > k as u64,
        None => n as f64 >= p.min_fraction * win as f64,
    }
}

/// Apply Lee's sigma filter to every channel of an image.
///
/// # Arguments
/// * `image` — `(rows, cols, channels)` samples of any [`Sample`] type.
/// * `params` — see [`SigmaParams`].
///
/// Outputs have the input's type; integer means are rounded half up.
///
/// # Errors
/// [`Error::Empty`] for an image without pixels, [`Error::Parameter`] for a
/// negative or non-finite σ or range factor, a fraction outside `[0, 1]`
/// or zero iterations, [`Error::OutOfRange`] / [`Error::NonFinite`] for
/// float samples outside `[0, 1]`.
///
/// # Example
/// ```
/// use ndarray::Array3;
/// use chromaseg::filter::{sigma_filter, SigmaParams};
/// let mut img = Array3::<u8>::from_elem((5, 5, 1), 100);
/// img[[2, 2, 0]] = 104; // within 2σ = 16 of its neighbours: smoothed
/// img[[0, 0, 0]] = 200; // an edge-like outlier: kept
/// let out = sigma_filter(img.view(), &SigmaParams { half_window: 1, ..Default::default() }).unwrap();
/// assert_eq!(out[[2, 2, 0]], 100); // (8·100 + 104) / 9 = 100.4
/// assert_eq!(out[[0, 0, 0]], 200);
/// ```
pub fn sigma_filter<T: Sample>(image: ArrayView3<'_, T>, params: &SigmaParams) -> Result<Array3<T>> {
    let (h, w, c) = image.dim();
    if h == 0 || w == 0 || c == 0 {
        return Err(Error::Empty {
            what: "image",
            shape: fmt_shape(image.shape()),
        });
    }
    check(params)?;
    let src = image.as_standard_layout();
    let s = src.as_slice().expect("standard layout");
    crate::color::check_samples(s, "image", true)?;
    let mut cur: Vec<T> = s.to_vec();
    let mut next: Vec<T> = vec![T::default(); s.len()];
    for _ in 0..params.iterations {
        pass(&cur, &mut next, h, w, c, params);
        std::mem::swap(&mut cur, &mut next);
    }
    Ok(Array3::from_shape_vec((h, w, c), cur).expect("same shape"))
}

fn check(p: &SigmaParams) -> Result<()> {
    if !(p.sigma.is_finite() && p.sigma >= 0.0) {
        return Err(Error::param(
            "sigma",
            format!("must be finite and >= 0, got {}", p.sigma),
        ));
    }
    if !(p.range_factor.is_finite() && p.range_factor >= 0.0) {
        return Err(Error::param(
            "range_factor",
            format!("must be finite and >= 0, got {}", p.range_factor),
        ));
    }
    if !(0.0..=1.0).contains(&p.min_fraction) {
        return Err(Error::param(
            "min_fraction",
            format!("must lie in [0, 1], got {}", p.min_fraction),
        ));
    }
    if p.iterations == 0 {
        return Err(Error::param("iterations", "must be at least 1"));
    }
    Ok(())
}

/// One pass, row blocks in parallel.
fn pass<T: Sample>(src: &[T], dst: &mut [T], h: usize, w: usize, c: usize, p: &SigmaParams) {
    let hw = p.half_window.min(h.max(w));
    let delta8 = p.range_factor * p.sigma;
    if T::INTEGER && T::FULL == 255.0 {
        let dl = delta8.floor().min(255.0) as usize;
        if direct::available(hw, dl) && direct::faster(hw, dl) {
            return pass_direct(src, dst, h, w, c, p, hw, dl);
        }
    }
    pass_scalar(src, dst, h, w, c, p);
}

/// The smallest in-range count (centre included) accepted for a window of
/// `win` pixels, for every `win` in `0..=max_win` (`u32::MAX`: none).
fn thresholds(p: &SigmaParams, max_win: usize) -> Vec<u32> {
    (0..=max_win as u64)
        .map(|win| {
            let mut n = match p.min_count {
                Some(k) => (k as u64).saturating_add(1),
                None => (p.min_fraction * win as f64).ceil() as u64,
            };
            // `enough` is monotone in n: settle the f64 rounding both ways.
            while n > 0 && enough(p, n - 1, win) {
                n -= 1;
            }
            while n <= win && !enough(p, n, win) {
                n += 1;
            }
            if n > win {
                u32::MAX
            } else {
                n as u32
            }
        })
        .collect()
}

/// One pass of the direct vectorised kernel ([`direct`]), 8-bit samples.
#[allow(clippy::too_many_arguments)]
fn pass_direct<T: Sample>(
    src: &[T],
    dst: &mut [T],
    h: usize,
    w: usize,
    c: usize,
    p: &SigmaParams,
    hw: usize,
    dl: usize,
) {
    let planes = direct::Planes::new(src, h, w, c, hw);
    let thr = thresholds(p, (2 * hw + 1) * (2 * hw + 1));
    let stride = planes.stride;
    let rows = crate::parallel::rows_per_task(w * c).max(1);
    crate::parallel::for_each_chunk_mut(dst, rows * w * c, |i, d| {
        let r0 = i * rows;
        let r1 = r0 + d.len() / (w * c);
        let mut out = vec![0u8; w.div_ceil(32) * 32];
        let mut fails = Vec::new();
        for ch in 0..c {
            let plane = &planes.data[ch * h * stride..(ch + 1) * h * stride];
            for r in r0..r1 {
                fails.clear();
                let job = direct::Row {
                    plane,
                    pad: &planes.pad,
                    stride,
                    w,
                    hw,
                    dl,
                    r,
                    rows: r.saturating_sub(hw)..(r + hw + 1).min(h),
                    thr: &thr,
                };
                let want_fails = p.fallback == SigmaFallback::NeighbourMean;
                direct::row(&job, &mut out, want_fails, &mut fails);
                let drow = &mut d[(r - r0) * w * c..(r - r0 + 1) * w * c];
                let o = &out[..w];
                match c {
                    1 => direct::scatter::<T, 1>(o, ch, drow),
                    2 => direct::scatter::<T, 2>(o, ch, drow),
                    3 => direct::scatter::<T, 3>(o, ch, drow),
                    4 => direct::scatter::<T, 4>(o, ch, drow),
                    _ => {
                        for (px, &v) in drow.chunks_exact_mut(c).zip(o) {
                            px[ch] = T::from_raw(v as u32);
                        }
                    }
                }
                if want_fails {
                    for &x in &fails {
                        drow[x * c + ch] = store(fallback(src, h, w, c, ch, r, x, p));
                    }
                }
            }
        }
    });
}

/// One pass of the scalar kernels (histograms for 8-bit samples, direct
/// loops otherwise), row blocks in parallel.
fn pass_scalar<T: Sample>(src: &[T], dst: &mut [T], h: usize, w: usize, c: usize, p: &SigmaParams) {
    let hw = p.half_window.min(h.max(w));
    let delta8 = p.range_factor * p.sigma;
    let rows = crate::parallel::rows_per_task(w * c).max(1);
    crate::parallel::for_each_chunk_mut(dst, rows * w * c, |i, d| {
        let r0 = i * rows;
        let r1 = r0 + d.len() / (w * c);
        for ch in 0..c {
            let st = Strip {
                src,
                h,
                w,
                c,
                ch,
                r0,
                r1,
                hw,
            };
            if T::INTEGER && T::FULL == 255.0 {
                strip_u8(&st, d, delta8, p);
            } else {
                strip_direct(&st, d, delta8 * T::FULL / 255.0, p);
            }
        }
    });
}

/// Rows `r0..r1` of channel `ch` of an `h × w × c` image, filtered with a
/// half window `hw`.
#[derive(Clone, Copy)]
struct Strip<'a, T> {
    src: &'a [T],
    h: usize,
    w: usize,
    c: usize,
    ch: usize,
    r0: usize,
    r1: usize,
    hw: usize,
}

/// The fallback value of pixel `(r, x)`.
#[inline]
#[allow(clippy::too_many_arguments)]
fn fallback<T: Sample>(
    src: &[T],
    h: usize,
    w: usize,
    c: usize,
    ch: usize,
    r: usize,
    x: usize,
    p: &SigmaParams,
) -> f64 {
    let v = src[(r * w + x) * c + ch].to_f64();
    match p.fallback {
        SigmaFallback::Keep => v,
        SigmaFallback::NeighbourMean => {
            let (mut s, mut n) = (0.0, 0u32);
            for rr in r.saturating_sub(1)..(r + 2).min(h) {
                for xx in x.saturating_sub(1)..(x + 2).min(w) {
                    if rr != r || xx != x {
                        s += src[(rr * w + xx) * c + ch].to_f64();
                        n += 1;
                    }
                }
            }
            if n == 0 {
                v
            } else {
                s / n as f64
            }
        }
    }
}

/// Integer samples: round half up; floats as they are.
#[inline]
fn store<T: Sample>(v: f64) -> T {
    if T::INTEGER {
        T::from_raw((v + 0.5).floor().clamp(0.0, T::FULL) as u32)
    } else {
        T::from_unit(v / T::FULL)
    }
}

/// Direct O(w²) filter of rows `r0..r1` of channel `ch`.
fn strip_direct<T: Sample>(st: &Strip<'_, T>, d: &mut [T], delta: f64, p: &SigmaParams) {
    let Strip {
        src,
        h,
        w,
        c,
        ch,
        r0,
        r1,
        hw,
    } = *st;
    for r in r0..r1 {
        let (ya, yb) = (r.saturating_sub(hw), (r + hw + 1).min(h));
        for x in 0..w {
            let (xa, xb) = (x.saturating_sub(hw), (x + hw + 1).min(w));
            let v = src[(r * w + x) * c + ch].to_f64();
            let (mut s, mut n) = (0.0f64, 0u64);
            for yy in ya..yb {
                for xx in xa..xb {
                    let q = src[(yy * w + xx) * c + ch].to_f64();
                    if (q - v).abs() <= delta {
                        s += q;
                        n += 1;
                    }
                }
            }
            let win = ((yb - ya) * (xb - xa)) as u64;
            let out = if enough(p, n, win) {
                s / n as f64
            } else {
                fallback(src, h, w, c, ch, r, x, p)
            };
            d[((r - r0) * w + x) * c + ch] = store(out);
        }
    }
}

/// 8-bit samples: sliding column histograms, O(256 + Δ) per pixel.
fn strip_u8<T: Sample>(st: &Strip<'_, T>, d: &mut [T], delta8: f64, p: &SigmaParams) {
    let Strip {
        src,
        h,
        w,
        c,
        ch,
        r0,
        r1,
        hw,
    } = *st;
    // |q − v| ≤ Δ for integers q, v  ⇔  |q − v| ≤ ⌊Δ⌋.
    let dl = delta8.floor().min(255.0) as usize;
    let px = |r: usize, x: usize| src[(r * w + x) * c + ch].index();
    let mut cols: Vec<[u32; 256]> = vec![[0; 256]; w];
    let add_row = |cols: &mut Vec<[u32; 256]>, r: usize, sign: bool| {
        for (x, col) in cols.iter_mut().enumerate() {
            let v = px(r, x);
            if sign {
                col[v] += 1;
            } else {
                col[v] -= 1;
            }
        }
    };
    let (ya, yb) = (r0.saturating_sub(hw), (r0 + hw + 1).min(h));
    for r in ya..yb {
        add_row(&mut cols, r, true);
    }
    let mut kern = [0u32; 256];
    for r in r0..r1 {
        if r > r0 {
            if r > hw {
                add_row(&mut cols, r - hw - 1, false);
            }
            if r + hw < h {
                add_row(&mut cols, r + hw, true);
            }
        }
        let rows_in = ((r + hw + 1).min(h) - r.saturating_sub(hw)) as u64;
        kern.fill(0);
        for col in &cols[..(hw + 1).min(w)] {
            for (k, v) in kern.iter_mut().zip(col.iter()) {
                *k += v;
            }
        }
        let (ra, rb) = (r.saturating_sub(hw), (r + hw + 1).min(h));
        for x in 0..w {
            if x > 0 {
                // Entering and leaving columns: pixel by pixel for small
                // windows (2·rows updates, Huang), whole column histograms
                // for large ones (256 bins, Perreault & Hébert), so a step
                // never costs more than ~128 updates whatever the window.
                let by_pixel = 2 * (rb - ra) <= 128;
                if x + hw < w {
                    if by_pixel {
                        for rr in ra..rb {
                            kern[px(rr, x + hw)] += 1;
                        }
                    } else {
                        for (k, v) in kern.iter_mut().zip(cols[x + hw].iter()) {
                            *k += v;
                        }
                    }
                }
                if x > hw {
                    if by_pixel {
                        for rr in ra..rb {
                            kern[px(rr, x - hw - 1)] -= 1;
                        }
                    } else {
                        for (k, v) in kern.iter_mut().zip(cols[x - hw - 1].iter()) {
                            *k -= v;
                        }
                    }
                }
            }
            let v = px(r, x);
            let (a, b) = (v.saturating_sub(dl), (v + dl).min(255));
            // Two plain reductions (they vectorise): n = Σ cnt and
            // Σ (a + k)·cnt = a·n + Σ k·cnt, with k ≤ 255 and counts ≤ the
            // window, so Σ k·cnt fits u64 trivially.
            let bins = &kern[a..=b];
            let n: u64 = bins.iter().map(|&c| c as u64).sum();
            let ramp: u64 = bins.iter().zip(0u64..).map(|(&c, k)| k * c as u64).sum();
            let s = a as u64 * n + ramp;
            let win = rows_in * ((x + hw + 1).min(w) - x.saturating_sub(hw)) as u64;
            let out = if enough(p, n, win) {
                // Round half up, exactly: ⌊(2s + n) / 2n⌋.
                T::from_raw(((2 * s + n) / (2 * n)) as u32)
            } else {
                store(fallback(src, h, w, c, ch, r, x, p))
            };
            d[((r - r0) * w + x) * c + ch] = out;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 64-bit LCG (no `rand` dependency).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> u32 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (self.0 >> 33) as u32
        }
        fn below(&mut self, n: usize) -> usize {
            self.next() as usize % n
        }
    }

    /// Random images: uniform, clustered (many in range) or extreme (0 and
    /// 255 side by side).
    fn image(rng: &mut Lcg, len: usize) -> Vec<u8> {
        let kind = rng.below(3);
        let centre = rng.below(256) as i32;
        (0..len)
            .map(|_| match kind {
                0 => rng.below(256) as u8,
                1 => (centre + rng.below(41) as i32 - 20).clamp(0, 255) as u8,
                _ => [0u8, 255, 1, 254, 128][rng.below(5)],
            })
            .collect()
    }

    #[test]
    fn direct_pass_matches_the_scalar_passes() {
        let mut rng = Lcg(42);
        let mut ran = 0;
        for trial in 0..600 {
            // The second half runs the SSE2 kernel.
            direct::FORCE_SSE2.store(trial >= 300, std::sync::atomic::Ordering::Relaxed);
            let (h, w, c) = (1 + rng.below(40), 1 + rng.below(80), 1 + rng.below(4));
            let hw = [0, 1, 2, 3, 6, 7, 8, 12, 16, 60][rng.below(10)];
            let dl = [0usize, 1, 5, 16, 40, 63, 64, 100, 126][rng.below(9)];
            let p = SigmaParams {
                half_window: hw,
                sigma: dl as f64 + 0.5,
                range_factor: 1.0,
                min_fraction: [0.0, 0.09, 0.5, 1.0][rng.below(4)],
                min_count: [None, Some(0), Some(3), Some(10_000)][rng.below(4)],
                fallback: [SigmaFallback::Keep, SigmaFallback::NeighbourMean][trial % 2],
                iterations: 1,
            };
            let hw_eff = hw.min(h.max(w));
            if !direct::available(hw_eff, dl) {
                continue;
            }
            let src = image(&mut rng, h * w * c);
            let mut want = vec![0u8; src.len()];
            let mut got = vec![0u8; src.len()];
            pass_scalar(&src, &mut want, h, w, c, &p);
            pass_direct(&src, &mut got, h, w, c, &p, hw_eff, dl);
            ran += 1;
            if let Some(i) = (0..got.len()).find(|&i| got[i] != want[i]) {
                panic!(
                    "trial {trial}: {h}x{w}x{c} hw={hw} dl={dl} {p:?}: sample {i} got {} want {}",
                    got[i], want[i]
                );
            }
        }
        direct::FORCE_SSE2.store(false, std::sync::atomic::Ordering::Relaxed);
        assert!(ran > 300, "{ran} trials ran");
    }

    #[test]
    fn f32_mean_is_exact() {
        // The kernel's ⌊st / n + ½⌋ = ⌊(2st + n) / 2n⌋ in f32, for every
        // n ≤ 300 and st ≤ 252·n, and random n < 2¹⁵, st ≤ 65535.
        let f = |st: i64, n: i64| ((st as f32 + n as f32 * 0.5) / n as f32) as i64;
        for n in 1i64..=300 {
            for st in 0..=252 * n {
                assert_eq!(f(st, n), (2 * st + n) / (2 * n), "n={n} st={st}");
            }
        }
        let mut rng = Lcg(7);
        for _ in 0..2_000_000 {
            let n = 1 + rng.below(32767) as i64;
            let st = rng.below((252 * n as usize).min(65535) + 1) as i64;
            assert_eq!(f(st, n), (2 * st + n) / (2 * n), "n={n} st={st}");
        }
    }

    #[test]
    fn thresholds_agree_with_the_rule() {
        for p in [
            SigmaParams::default(),
            SigmaParams {
                min_fraction: 1.0,
                ..Default::default()
            },
            SigmaParams {
                min_fraction: 0.0,
                ..Default::default()
            },
            SigmaParams {
                min_fraction: 0.3,
                ..Default::default()
            },
            SigmaParams {
                min_count: Some(5),
                ..Default::default()
            },
        ] {
            let thr = thresholds(&p, 300);
            for (win, &t) in thr.iter().enumerate() {
                for n in 0..=win as u64 {
                    assert_eq!(enough(&p, n, win as u64), n >= t as u64, "{p:?} win={win} n={n}");
                }
            }
        }
    }
}

#[cfg(test)]
mod timing {
    use super::*;

    /// Calibration of `direct::faster` (not a test: prints medians).
    /// `cargo test --release --lib sigma_calibrate -- --ignored --nocapture`;
    /// `CAL_DL=16 CAL_HW=2,6` restrict Δ and w, `CAL_SSE=1` adds the SSE2
    /// kernel, `RAYON_NUM_THREADS` sets the threads.
    #[test]
    #[ignore]
    fn sigma_calibrate() {
        let (h, w) = (480, 640);
        let src: Vec<u8> = (0..h * w)
            .map(|i| ((i % w) / 3 + (i / w) / 4 + (i * 7919 % 9)) as u8)
            .collect();
        let mut dst = vec![0u8; src.len()];
        let med = |f: &mut dyn FnMut()| {
            let mut t: Vec<f64> = (0..9)
                .map(|_| {
                    let t0 = std::time::Instant::now();
                    f();
                    t0.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            t.sort_by(|a, b| a.partial_cmp(b).unwrap());
            t[4]
        };
        for sse in [false, true]
            .into_iter()
            .take(1 + std::env::var("CAL_SSE").is_ok() as usize)
        {
            direct::FORCE_SSE2.store(sse, std::sync::atomic::Ordering::Relaxed);
            for dl in std::env::var("CAL_DL")
                .map(|s| vec![s.parse::<usize>().unwrap()])
                .unwrap_or(vec![16usize, 40, 100])
            {
                for hw in std::env::var("CAL_HW")
                    .map(|s| {
                        s.split(",")
                            .map(|v| v.parse::<usize>().unwrap())
                            .collect::<Vec<_>>()
                    })
                    .unwrap_or(vec![1usize, 2, 4, 6, 8, 10, 12, 14, 16, 20])
                {
                    if !direct::available(hw, dl) {
                        continue;
                    }
                    let p = SigmaParams {
                        half_window: hw,
                        sigma: dl as f64,
                        range_factor: 1.0,
                        ..Default::default()
                    };
                    let td = med(&mut || pass_direct(&src, &mut dst, h, w, 1, &p, hw, dl));
                    let th = med(&mut || pass_scalar(&src, &mut dst, h, w, 1, &p));
                    println!("sse2={sse} dl={dl} hw={hw}: direct {td:.3} ms, hist {th:.3} ms");
                }
            }
        }
    }
}
