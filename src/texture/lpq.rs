//! Local phase quantisation (Ojansivu & Heikkilä, ICISP 2008), sheet D.9,
//! with the semantics of the authors' `lpq.m` (2010 release).
//!
//! The short-term Fourier transform over an `m × m` window is evaluated at
//! the four frequencies `(α, 0)`, `(0, α)`, `(α, α)`, `(α, −α)`, `α = 1/m`,
//! with separable 1-D filters `w0` (real) and `w1` (complex), `w2 =
//! conj(w1)`: frequency 1 is `w0` vertically and `w1` horizontally, 2 is
//! `w1` and `w0`, 3 is `w1` and `w1`, 4 is `w1` and `w2` (convolutions, as
//! `conv2`). The eight real values `[Re F1, Im F1, …, Re F4, Im F4]` are
//! optionally whitened, `v ← Vᵀ v`, and bit `j` of the code is `v_j > 0`.
//!
//! The whitening matrix `V` comes from an SVD of `A · D · A`
//! ([`lpq_covariance`] returns `D`); this crate does no SVD itself: the
//! Python layer computes `V` with numpy (`chromaseg._texture_ext`) and
//! passes it in [`LpqParams::whitening`].
//!
//! The image is padded by `r = (m − 1)/2` with the border rule, so the
//! output is full size and its interior (`r` pixels from each side) is
//! `lpq.m`'s `'valid'` code image.

use super::border::{contiguous, dispatch, padded_rows};
use super::Border;
use crate::error::{Error, Result};
use ndarray::{Array3, ArrayView3};
use std::f64::consts::PI;

/// How the local frequency components are estimated (`lpq.m`'s
/// `freqestim`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FreqEstimation {
    /// STFT with a uniform window (`freqestim = 1`, the default).
    #[default]
    Uniform,
    /// STFT with a Gaussian window, σ = (m − 1)/4, `w1` made zero-mean
    /// (`freqestim = 2`).
    Gaussian,
    /// Gaussian-derivative quadrature filter pair, σ = 8/(m − 1)
    /// (`freqestim = 3`).
    Derivative,
}

/// The 1-D filters of `lpq.m` for one window size and estimation mode.
#[derive(Clone, Debug, PartialEq)]
pub struct LpqFilters {
    /// `w0`, real, `m` taps (index `t` is the offset `t − r`).
    pub w0: Vec<f64>,
    /// `w1` as `(re, im)`, `m` taps; `w2 = conj(w1)`.
    pub w1: Vec<(f64, f64)>,
}

/// Parameters of [`lpq`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LpqParams {
    /// Window size `m`, odd, ≥ 3 (default 3).
    pub window: usize,
    /// Frequency estimation (default [`FreqEstimation::Uniform`]).
    pub freq_estimation: FreqEstimation,
    /// The whitening matrix `V` (`lpq.m`'s, after its sign fix): the
    /// feature vector becomes `Vᵀ v`. `None` (default): no decorrelation.
    pub whitening: Option<[[f64; 8]; 8]>,
    /// Border rule of the `r`-pixel padding (default [`Border::Nearest`]).
    pub mode: Border,
}

impl Default for LpqParams {
    fn default() -> Self {
        LpqParams {
            window: 3,
            freq_estimation: FreqEstimation::Uniform,
            whitening: None,
            mode: Border::Nearest,
        }
    }
}

/// A component counts as positive when it exceeds `GUARD` times a bound on
/// its magnitude (255 times the L1 norm of its 2-D filter): components
/// that are exactly 0 in exact arithmetic (every component on a flat area)
/// then give bit 0 instead of the sign of a rounding error. This kernel's
/// f64 rounding is ~1e-15 of the bound; a numpy transcription of `lpq.m`
/// shows rounding noise up to ~6e-12 of it at such components, while the
/// genuine non-zero components of 8-bit test images (some made tiny by the
/// whitening's `A` perturbation) were all above 1e-9 of it.
const GUARD: f64 = 1e-11;

fn check_window(window: usize) -> Result<()> {
    if window < 3 || window % 2 == 0 {
        return Err(Error::param(
            "window",
            format!("must be odd and >= 3, got {window}"),
        ));
    }
    if window > 101 {
        return Err(Error::param("window", format!("must be <= 101, got {window}")));
    }
    Ok(())
}

/// The 1-D filters `w0`, `w1` exactly as `lpq.m` forms them.
///
/// # Errors
/// [`Error::Parameter`] unless `window` is odd, ≥ 3 and ≤ 101.
///
/// # Example
/// ```
/// use chromaseg::texture::{lpq_filters, FreqEstimation};
/// let f = lpq_filters(3, FreqEstimation::Uniform).unwrap();
/// assert_eq!(f.w0, vec![1.0; 3]);
/// assert!((f.w1[0].0 + 0.5).abs() < 1e-12 && f.w1[1] == (1.0, 0.0));
/// ```
pub fn lpq_filters(window: usize, freq: FreqEstimation) -> Result<LpqFilters> {
    check_window(window)?;
    let m = window;
    let r = (m - 1) / 2;
    let xs: Vec<f64> = (0..m).map(|t| t as f64 - r as f64).collect();
    let alpha = 1.0 / m as f64;
    let stft = |x: f64| {
        let a = -2.0 * PI * x * alpha;
        (a.cos(), a.sin())
    };
    Ok(match freq {
        FreqEstimation::Uniform => LpqFilters {
            w0: vec![1.0; m],
            w1: xs.iter().map(|&x| stft(x)).collect(),
        },
        FreqEstimation::Gaussian => {
            let sigma = (m as f64 - 1.0) / 4.0;
            let gs: Vec<f64> = xs
                .iter()
                .map(|&x| (-0.5 * (x / sigma).powi(2)).exp() / ((2.0 * PI).sqrt() * sigma))
                .collect();
            let w1: Vec<(f64, f64)> = xs
                .iter()
                .zip(&gs)
                .map(|(&x, &g)| {
                    let (c, s) = stft(x);
                    (g * c, g * s)
                })
                .collect();
            let mre = w1.iter().map(|v| v.0).sum::<f64>() / m as f64;
            let mim = w1.iter().map(|v| v.1).sum::<f64>() / m as f64;
            LpqFilters {
                w0: gs,
                w1: w1.iter().map(|&(a, b)| (a - mre, b - mim)).collect(),
            }
        }
        FreqEstimation::Derivative => {
            let sigma = 8.0 / (m as f64 - 1.0);
            let g0: Vec<f64> = xs
                .iter()
                .map(|&x| (-(x * x) * (2f64.sqrt() * sigma).powi(2)).exp())
                .collect();
            let mut g1 = vec![0.0; m];
            for u in 1..=r {
                let uf = u as f64;
                g1[r + u] = uf * (-(uf * uf) * sigma * sigma).exp();
            }
            let n0 = g0.iter().fold(0.0f64, |a, &v| a.max(v.abs()));
            let n1 = g1.iter().fold(0.0f64, |a, &v| a.max(v.abs()));
            let g0: Vec<f64> = g0.iter().map(|v| v / n0).collect();
            let g1: Vec<f64> = g1.iter().map(|v| v / n1).collect();
            // fftshift(ifft(ifftshift(G))): tap x = −r..r is
            // (1/m) Σ_k G[(k + r) mod m] · e^{+j2πkx/m}.
            let spatial = |g: &[f64]| -> Vec<(f64, f64)> {
                xs.iter()
                    .map(|&x| {
                        let (mut re, mut im) = (0.0, 0.0);
                        for k in 0..m {
                            let v = g[(k + r) % m];
                            let a = 2.0 * PI * (k as f64) * x / m as f64;
                            re += v * a.cos();
                            im += v * a.sin();
                        }
                        (re / m as f64, im / m as f64)
                    })
                    .collect()
            };
            let w0: Vec<f64> = spatial(&g0).into_iter().map(|v| v.0).collect();
            let w1 = spatial(&g1);
            // MATLAB's max: the largest value of a real vector; for a
            // complex one the largest magnitude (ties: largest phase angle).
            let max0 = w0.iter().cloned().fold(f64::NEG_INFINITY, f64::max).abs();
            let z = w1
                .iter()
                .cloned()
                .reduce(|a, b| {
                    let (ma, mb) = (a.0.hypot(a.1), b.0.hypot(b.1));
                    if mb > ma || (mb == ma && b.1.atan2(b.0) > a.1.atan2(a.0)) {
                        b
                    } else {
                        a
                    }
                })
                .expect("m >= 3 taps");
            let max1 = z.0.abs().max(z.1.abs());
            LpqFilters {
                w0: w0.iter().map(|v| v / max0).collect(),
                w1: w1.iter().map(|&(a, b)| (a / max1, b / max1)).collect(),
            }
        }
    })
}

/// The eight real 2-D filters `[Re q1, Im q1, …, Re q4, Im q4]` in the
/// separable form `Σ_a vertical_a ⊗ horizontal`: entry `[b][a]` is the
/// horizontal filter applied to the vertical response of `a ∈ {w0, Re w1,
/// Im w1}` (all zero when `a` does not contribute to component `b`).
fn base_filters(f: &LpqFilters) -> [[Vec<f64>; 3]; 8] {
    let m = f.w0.len();
    let c: Vec<f64> = f.w1.iter().map(|v| v.0).collect();
    let s: Vec<f64> = f.w1.iter().map(|v| v.1).collect();
    let w0 = f.w0.clone();
    let z = vec![0.0; m];
    let neg = |v: &[f64]| -> Vec<f64> { v.iter().map(|x| -x).collect() };
    [
        [c.clone(), z.clone(), z.clone()],  // Re F1 = w0 ⊗ c
        [s.clone(), z.clone(), z.clone()],  // Im F1 = w0 ⊗ s
        [z.clone(), w0.clone(), z.clone()], // Re F2 = c ⊗ w0
        [z.clone(), z.clone(), w0.clone()], // Im F2 = s ⊗ w0
        [z.clone(), c.clone(), neg(&s)],    // Re F3 = c ⊗ c − s ⊗ s
        [z.clone(), s.clone(), c.clone()],  // Im F3 = c ⊗ s + s ⊗ c
        [z.clone(), c.clone(), s.clone()],  // Re F4 = c ⊗ c + s ⊗ s
        [z.clone(), neg(&s), c.clone()],    // Im F4 = s ⊗ c − c ⊗ s
    ]
}

/// `D = M C Mᵀ` of `lpq.m`: the covariance of the eight filter responses
/// when pixel correlation is `ρ^‖x_i − x_j‖` (before the `A` perturbation
/// and the SVD, which the caller does: `lpq.m` takes `V` from
/// `svd(A·D·A)`, `A = diag(1.000007, …, 1.000001, 1)`, and flips each
/// column of `V` so that its largest-magnitude entry is positive).
///
/// # Errors
/// [`Error::Parameter`] for a bad window or `ρ` outside `(0, 1)`.
///
/// # Example
/// ```
/// use chromaseg::texture::{lpq_covariance, FreqEstimation};
/// let d = lpq_covariance(3, 0.9, FreqEstimation::Uniform).unwrap();
/// assert!((d[0][1] - d[1][0]).abs() < 1e-12 && d[0][0] > 0.0);
/// ```
pub fn lpq_covariance(window: usize, rho: f64, freq: FreqEstimation) -> Result<[[f64; 8]; 8]> {
    if !(rho > 0.0 && rho < 1.0) {
        return Err(Error::param("rho", format!("must lie in (0, 1), got {rho}")));
    }
    let f = lpq_filters(window, freq)?;
    let m = window;
    let base = base_filters(&f);
    let vert: [Vec<f64>; 3] = [
        f.w0.clone(),
        f.w1.iter().map(|v| v.0).collect(),
        f.w1.iter().map(|v| v.1).collect(),
    ];
    // 2-D filters, (row, col) flattened row-major.
    let q: Vec<Vec<f64>> = base
        .iter()
        .map(|b| {
            let mut k = vec![0.0; m * m];
            for (a, h) in b.iter().enumerate() {
                for i in 0..m {
                    for j in 0..m {
                        k[i * m + j] += vert[a][i] * h[j];
                    }
                }
            }
            k
        })
        .collect();
    let mut cov = vec![0.0; m * m * m * m];
    for p in 0..m * m {
        for t in 0..m * m {
            let (dy, dx) = ((p / m) as f64 - (t / m) as f64, (p % m) as f64 - (t % m) as f64);
            cov[p * m * m + t] = rho.powf((dy * dy + dx * dx).sqrt());
        }
    }
    let mut d = [[0.0; 8]; 8];
    for i in 0..8 {
        for j in 0..8 {
            let mut acc = 0.0;
            for p in 0..m * m {
                let mut inner = 0.0;
                for t in 0..m * m {
                    inner += cov[p * m * m + t] * q[j][t];
                }
                acc += q[i][p] * inner;
            }
            d[i][j] = acc;
        }
    }
    Ok(d)
}

/// The LPQ code image, one 8-bit code per channel.
///
/// # Arguments
/// * `image` — `(rows, cols, channels)` 8-bit samples.
/// * `params` — see [`LpqParams`].
///
/// Returns `(rows, cols, channels)` codes 0..=255 (256 bins), bit `j` set
/// when component `j` (after whitening) is positive. Components that are
/// 0 in exact arithmetic give bit 0 (see the guard in the module source):
/// a constant image codes 0 everywhere.
///
/// # Errors
/// [`Error::Empty`] for an image without pixels, [`Error::Parameter`] for
/// a bad window or a non-finite whitening matrix.
///
/// # Example
/// ```
/// use chromaseg::texture::{lpq, LpqParams};
/// use ndarray::Array3;
/// let flat = Array3::<u8>::from_elem((4, 5, 2), 90);
/// let codes = lpq(flat.view(), &LpqParams::default()).unwrap();
/// assert_eq!(codes.dim(), (4, 5, 2));
/// assert!(codes.iter().all(|&v| v == 0));
/// ```
pub fn lpq(image: ArrayView3<'_, u8>, params: &LpqParams) -> Result<Array3<u8>> {
    let f = lpq_filters(params.window, params.freq_estimation)?;
    if let Some(v) = &params.whitening {
        if v.iter().flatten().any(|x| !x.is_finite()) {
            return Err(Error::param("whitening", "must be finite"));
        }
    }
    let (src, h, w, c) = contiguous(&image)?;
    let m = params.window;
    let r = (m - 1) / 2;
    let base = base_filters(&f);
    // Combined horizontal filters per output component j: Σ_b V[b][j] base[b].
    let mut hf = vec![[vec![0.0f64; m], vec![0.0; m], vec![0.0; m]]; 8];
    for j in 0..8 {
        for b in 0..8 {
            let coef = match &params.whitening {
                Some(v) => v[b][j],
                None => (b == j) as u8 as f64,
            };
            for a in 0..3 {
                for t in 0..m {
                    hf[j][a][t] += coef * base[b][a][t];
                }
            }
        }
    }
    let vert: [Vec<f64>; 3] = [
        f.w0.clone(),
        f.w1.iter().map(|v| v.0).collect(),
        f.w1.iter().map(|v| v.1).collect(),
    ];
    let l1 = |v: &[f64]| v.iter().map(|x| x.abs()).sum::<f64>();
    let mut tau = [0.0f64; 8];
    for j in 0..8 {
        let bound: f64 = (0..3).map(|a| l1(&vert[a]) * l1(&hf[j][a])).sum();
        tau[j] = GUARD * 255.0 * bound;
    }
    // Taps in application order: the horizontal response at column x reads
    // the vertical response at padded column x + (m − 1 − t).
    let mut taps = vec![0.0f64; 8 * 3 * m];
    for j in 0..8 {
        for a in 0..3 {
            for t in 0..m {
                taps[(j * 3 + a) * m + (m - 1 - t)] = hf[j][a][t];
            }
        }
    }
    let mut vtaps = vec![0.0f64; 3 * m];
    for a in 0..3 {
        for t in 0..m {
            vtaps[a * m + (m - 1 - t)] = vert[a][t];
        }
    }
    let (t3, t5, t7) = (pack::<3>(&taps), pack::<5>(&taps), pack::<7>(&taps));
    let mode = params.mode;
    let mut out = vec![0u8; h * w * c];
    // Chunks of about PIXELS_PER_TASK pixels of one channel (each converts
    // 2r extra padded rows, so taller chunks waste less).
    crate::parallel::for_each_dst_chunk(&mut out, w * c, w, |rows, dst| {
        let n = rows.len();
        let pw = w + 2 * r;
        let mut pad = vec![0.0f64; (n + 2 * r) * pw];
        let mut vres = [vec![0.0f64; pw], vec![0.0f64; pw], vec![0.0f64; pw]];
        let mut codes = vec![0u8; w];
        let mut acc = vec![0.0f64; w];
        for ch in 0..c {
            padded_rows(&src, h, w, c, ch, r, rows.start..rows.end + 2 * r, mode, &mut pad);
            for i in 0..n {
                let lines = &pad[i * pw..(i + m) * pw];
                for a in 0..3 {
                    dispatch!(
                        vertical,
                        vertical_avx2,
                        (lines, pw, &vtaps[a * m..(a + 1) * m], &mut vres[a])
                    );
                }
                let v = [&vres[0][..], &vres[1][..], &vres[2][..]];
                match m {
                    3 => horizontal_dispatch::<3>(v, &t3, &tau, &mut acc, &mut codes),
                    5 => horizontal_dispatch::<5>(v, &t5, &tau, &mut acc, &mut codes),
                    7 => horizontal_dispatch::<7>(v, &t7, &tau, &mut acc, &mut codes),
                    _ => horizontal_any(v, &taps, m, &tau, &mut codes),
                }
                let o = i * w * c;
                super::border::scatter(&codes, ch, c, &mut dst[o..o + w * c]);
            }
        }
    });
    Ok(Array3::from_shape_vec((h, w, c), out).expect("h × w × c"))
}

/// The taps as `[j][a][t]` arrays when the window is `M` (zeros otherwise).
fn pack<const M: usize>(taps: &[f64]) -> [[[f64; M]; 3]; 8] {
    let mut p = [[[0.0; M]; 3]; 8];
    if taps.len() == 24 * M {
        for j in 0..8 {
            for a in 0..3 {
                p[j][a].copy_from_slice(&taps[(j * 3 + a) * M..(j * 3 + a + 1) * M]);
            }
        }
    }
    p
}

/// `out[x] = Σ_t taps[t] · lines[t][x]` over `m = taps.len()` lines.
#[inline(always)]
fn vertical(lines: &[f64], pw: usize, taps: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for (t, &k) in taps.iter().enumerate() {
        let line = &lines[t * pw..(t + 1) * pw];
        for (o, &v) in out.iter_mut().zip(line) {
            *o += k * v;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn vertical_avx2(lines: &[f64], pw: usize, taps: &[f64], out: &mut [f64]) {
    vertical(lines, pw, taps, out)
}

/// Codes of one row: component `j` at column `x` is
/// `Σ_a Σ_t taps[j][a][t] · v[a][x + t]`, bit `j` set when it exceeds
/// `tau[j]`.
#[inline(always)]
fn horizontal<const M: usize, const FMA: bool>(
    v: [&[f64]; 3],
    taps: &[[[f64; M]; 3]; 8],
    tau: &[f64; 8],
    acc: &mut [f64],
    out: &mut [u8],
) {
    let w = out.len();
    let (v0, v1, v2) = (&v[0][..w + M - 1], &v[1][..w + M - 1], &v[2][..w + M - 1]);
    #[inline(always)]
    fn mac<const FMA: bool>(acc: f64, k: f64, x: f64) -> f64 {
        if FMA {
            k.mul_add(x, acc)
        } else {
            acc + k * x
        }
    }
    // The code is summed as a float of powers of two (compare, mask, add
    // per component), which vectorises far better than packing bytes.
    const BITS: [f64; 8] = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0];
    let _ = acc;
    for x in 0..w {
        let mut code = 0.0f64;
        for j in 0..8 {
            let mut g = 0.0;
            for t in 0..M {
                g = mac::<FMA>(g, taps[j][0][t], v0[x + t]);
                g = mac::<FMA>(g, taps[j][1][t], v1[x + t]);
                g = mac::<FMA>(g, taps[j][2][t], v2[x + t]);
            }
            code += if g > tau[j] { BITS[j] } else { 0.0 };
        }
        out[x] = code as u8;
    }
}

/// [`horizontal`] built for AVX2 with fused multiply-adds (rounding
/// differs from the plain build by ~1e-16 of the bound, far below the
/// guard, so the codes are the same).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn horizontal_fma<const M: usize>(
    v: [&[f64]; 3],
    taps: &[[[f64; M]; 3]; 8],
    tau: &[f64; 8],
    acc: &mut [f64],
    out: &mut [u8],
) {
    horizontal::<M, true>(v, taps, tau, acc, out)
}

/// Run [`horizontal`], through the AVX2 + FMA build when the CPU has both.
fn horizontal_dispatch<const M: usize>(
    v: [&[f64]; 3],
    taps: &[[[f64; M]; 3]; 8],
    tau: &[f64; 8],
    acc: &mut [f64],
    out: &mut [u8],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            return unsafe { horizontal_fma::<M>(v, taps, tau, acc, out) };
        }
    }
    horizontal::<M, false>(v, taps, tau, acc, out)
}

/// [`horizontal`] for any window size.
fn horizontal_any(v: [&[f64]; 3], taps: &[f64], m: usize, tau: &[f64; 8], out: &mut [u8]) {
    for (x, o) in out.iter_mut().enumerate() {
        let mut code = 0u8;
        for j in 0..8 {
            let mut g = 0.0;
            for t in 0..m {
                for a in 0..3 {
                    g += taps[(j * 3 + a) * m + t] * v[a][x + t];
                }
            }
            code |= ((g > tau[j]) as u8) << j;
        }
        *o = code;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct 2-D complex STFT on the clamped image.
    fn slow(img: &Array3<u8>, m: usize, freq: FreqEstimation) -> (Vec<[f64; 8]>, Array3<u8>) {
        let f = lpq_filters(m, freq).unwrap();
        let (h, w, _) = img.dim();
        let r = (m / 2) as isize;
        let w1: Vec<(f64, f64)> = f.w1.clone();
        let w0: Vec<(f64, f64)> = f.w0.iter().map(|&v| (v, 0.0)).collect();
        let w2: Vec<(f64, f64)> = w1.iter().map(|&(a, b)| (a, -b)).collect();
        let pairs = [(&w0, &w1), (&w1, &w0), (&w1, &w1), (&w1, &w2)];
        let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
        let mut vals = Vec::new();
        let mut codes = Array3::<u8>::zeros((h, w, 1));
        for y in 0..h as isize {
            for x in 0..w as isize {
                let mut v = [0.0; 8];
                for (p, (fv, fh)) in pairs.iter().enumerate() {
                    let (mut re, mut im) = (0.0, 0.0);
                    for ky in -r..=r {
                        for kx in -r..=r {
                            let yy = (y - ky).clamp(0, h as isize - 1) as usize;
                            let xx = (x - kx).clamp(0, w as isize - 1) as usize;
                            let k = mul(fv[(ky + r) as usize], fh[(kx + r) as usize]);
                            re += img[[yy, xx, 0]] as f64 * k.0;
                            im += img[[yy, xx, 0]] as f64 * k.1;
                        }
                    }
                    v[2 * p] = re;
                    v[2 * p + 1] = im;
                }
                codes[[y as usize, x as usize, 0]] = (0..8).map(|j| ((v[j] > 1e-6) as u8) << j).sum();
                vals.push(v);
            }
        }
        (vals, codes)
    }

    #[test]
    fn matches_the_direct_stft() {
        let mut state = 7u64;
        let img = Array3::from_shape_fn((12, 15, 1), |_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) % 7) as u8 * 30
        });
        for m in [3, 5, 7, 9] {
            for freq in [
                FreqEstimation::Uniform,
                FreqEstimation::Gaussian,
                FreqEstimation::Derivative,
            ] {
                let p = LpqParams {
                    window: m,
                    freq_estimation: freq,
                    ..Default::default()
                };
                let got = lpq(img.view(), &p).unwrap();
                let (vals, want) = slow(&img, m, freq);
                for (i, (g, wv)) in got.iter().zip(want.iter()).enumerate() {
                    let ambiguous = vals[i].iter().any(|v| v.abs() < 1e-6);
                    assert!(ambiguous || g == wv, "m={m} {freq:?} pixel {i}: {g} vs {wv}");
                }
            }
        }
    }

    #[test]
    fn fma_and_plain_builds_give_the_same_codes() {
        let mut state = 3u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let w = 301;
        let rows: Vec<Vec<f64>> = (0..3)
            .map(|_| (0..w + 2).map(|_| (next() * 40.0).floor() - 20.0).collect())
            .collect();
        let mut taps = [[[0.0; 3]; 3]; 8];
        for t in taps.iter_mut().flatten().flatten() {
            *t = next() - 0.5;
        }
        let tau = [1e-9; 8];
        let v = [&rows[0][..], &rows[1][..], &rows[2][..]];
        let (mut a, mut b) = (vec![0u8; w], vec![0u8; w]);
        let mut acc = vec![0.0; w];
        horizontal::<3, false>(v, &taps, &tau, &mut acc, &mut a);
        horizontal_dispatch::<3>(v, &taps, &tau, &mut acc, &mut b);
        assert_eq!(a, b);
    }

    #[test]
    fn rejects_bad_windows() {
        let img = Array3::<u8>::zeros((3, 3, 1));
        for window in [0, 1, 2, 4, 103] {
            let p = LpqParams {
                window,
                ..Default::default()
            };
            assert!(matches!(lpq(img.view(), &p), Err(Error::Parameter { .. })));
        }
    }
}
