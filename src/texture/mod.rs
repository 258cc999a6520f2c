//! Texture code images (sheet D): the LBP family (D.1–D.6, D.8) and LDP,
//! LPQ and SDH (D.7, D.9, D.10).
//!
//! Every operator maps each pixel of each channel of an 8-bit image to one
//! or more integer codes, computed from the pixel (the centre `g_c`) and `P`
//! neighbours `g_p`. The region descriptors of the sky classifier are
//! per-region histograms of these codes
//! ([`crate::region::code_histograms`]).
//!
//! | operator | neighbours | planes `K` per channel | bins per plane |
//! |---|---|---|---|
//! | [`lbp`] | circular (bilinear) or square | 1 | `2^P` (ror `2^P`, riu2 `P+2`, u2 `P(P−1)+3`) |
//! | [`cs_lbp`] | circular | 1 | `2^(P/2)` |
//! | [`oc_lbp`] | circular | `P/4` | 16 |
//! | [`ltp`] | 3×3 square | 2 (upper, lower) | 256 (u2: 59) |
//! | [`iltp`] | 3×3 square, centre included | 2 (upper, lower) | 512 |
//! | [`lqp`] | 3×3 square | 4 (k = 2, 1, −1, −2) | 256 |
//! | [`lbp3d`] | 3×3 square | 4 (sign, magnitude bits 2, 1, 0) | 256 |
//! | [`ldp()`] | 5×5 support | 4 (0°, 45°, 90°, 135°) | 256 |
//! | [`lpq()`] | m×m window | 1 | 256 |
//! | [`sdh()`] | pixel pairs at each displacement | 2 per displacement | `2G − 1` |
//!
//! ## Conventions
//! * Input: `(H, W, C)` `u8` views, any `C ≥ 1`, any strides.
//! * Output: a fresh `(H, W, C·K)` array, channel-major: plane `c·K + k` is
//!   code `k` of channel `c`. `u8` when every code fits, else `u16`.
//! * Neighbour `p` of centre `(r, c)` sits at row offset `−R·sin(2πp/P)` and
//!   column offset `+R·cos(2πp/P)`: `p = 0` is east, the order runs
//!   counter-clockwise on screen, and bit `p` has weight `2^p` (as
//!   scikit-image and the Oulu `lbp.m`).
//! * Borders ([`Border`]): samples outside the image are those of the
//!   nearest edge pixel (replicate, the default) or 0 (scikit-image's LBP).
//! * Circular sampling is bilinear interpolation with the offsets rounded to
//!   5 decimals (as scikit-image does) and evaluated **exactly**: the
//!   weights are integers out of `10^10`, so a sample that equals the
//!   centre (a flat area) always counts as `≥`.
//! * Every pixel is independent: rows are processed in parallel chunks and
//!   the result does not depend on the number of threads.

mod border;
mod lbp;
mod ldp;
mod lpq;
mod sdh;
mod square;

pub use ldp::{ldp, LdpParams, LDP_PLANES};
pub use lpq::{lpq, lpq_covariance, lpq_filters, FreqEstimation, LpqFilters, LpqParams};
pub use sdh::{sdh, SdhCodes, SdhParams};

pub use lbp::{
    cs_lbp, lbp, lbp_bins, lbp_mapping, oc_lbp, CsLbpParams, LbpMethod, LbpParams, OcLbpParams, Sampling,
};
pub use square::{iltp, lbp3d, lqp, ltp, IltpParams, Lbp3dParams, LqpParams, LtpMapping, LtpParams};

use crate::error::{fmt_shape, Error, Result};
use crate::parallel::for_each_dst_chunk;
use ndarray::{Array3, ArrayView3};

/// What a neighbour outside the image reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Border {
    /// The nearest edge pixel (coordinates clamped into the image).
    #[default]
    Nearest,
    /// Zero (scikit-image's `local_binary_pattern` semantics).
    Constant,
}

/// A code image whose sample type depends on the parameters
/// (`u8` when every code is below 256, else `u16`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CodeImage {
    /// Codes below 256.
    U8(Array3<u8>),
    /// Codes up to 65535.
    U16(Array3<u16>),
}

impl CodeImage {
    /// The shape `(H, W, C·K)`.
    pub fn shape(&self) -> &[usize] {
        match self {
            CodeImage::U8(a) => a.shape(),
            CodeImage::U16(a) => a.shape(),
        }
    }

    /// The codes widened to `u16`.
    pub fn to_u16(&self) -> Array3<u16> {
        match self {
            CodeImage::U8(a) => a.mapv(u16::from),
            CodeImage::U16(a) => a.clone(),
        }
    }
}

/// A code sample (`u8` or `u16`), for scratch rows and outputs.
pub(crate) trait Code: Copy + Default + Send + Sync + 'static {
    fn from_u16(v: u16) -> Self;
    fn to_u16(self) -> u16;
}
impl Code for u8 {
    #[inline(always)]
    fn from_u16(v: u16) -> Self {
        v as u8
    }
    #[inline(always)]
    fn to_u16(self) -> u16 {
        self as u16
    }
}
impl Code for u16 {
    #[inline(always)]
    fn from_u16(v: u16) -> Self {
        v
    }
    #[inline(always)]
    fn to_u16(self) -> u16 {
        self
    }
}

/// The channels of an image, deinterleaved and padded by `margin` pixels on
/// every side according to the border rule. Padded row `py` of channel
/// `ch` starts at `(py·C + ch)·(w + 2m)`: the rows of all channels of one
/// image row are adjacent, and [`Padded::stride`] is the distance between
/// two rows of the same channel.
pub(crate) struct Padded {
    pub data: Vec<u8>,
    pub h: usize,
    pub w: usize,
    pub c: usize,
    pub margin: usize,
    /// Row pitch of one channel (`C·(w + 2m)`).
    pub stride: usize,
}

impl Padded {
    /// Pad every channel of `img` (parallel over padded rows).
    pub fn new(img: ArrayView3<u8>, margin: usize, border: Border) -> Result<Self> {
        let (h, w, c) = img.dim();
        if h == 0 || w == 0 || c == 0 {
            return Err(Error::Empty {
                what: "image",
                shape: fmt_shape(img.shape()),
            });
        }
        let pw = w + 2 * margin;
        let stride = c * pw;
        let len = (h + 2 * margin)
            .checked_mul(stride)
            .ok_or_else(|| Error::param("image", "too large to pad"))?;
        let std = img.as_standard_layout();
        let src = std.as_slice().expect("standard layout is contiguous");
        let mut data = vec![0u8; len];
        for_each_dst_chunk(&mut data, stride, pw, |rows, d| {
            for (py, row) in rows.zip(d.chunks_exact_mut(stride)) {
                let y = py as isize - margin as isize;
                if !(0..h as isize).contains(&y) && border == Border::Constant {
                    continue; // already zero
                }
                let sy = y.clamp(0, h as isize - 1) as usize;
                let srow = &src[sy * w * c..(sy + 1) * w * c];
                pad_row_dispatch(srow, row, c, w, margin, border);
            }
        });
        Ok(Padded {
            data,
            h,
            w,
            c,
            margin,
            stride,
        })
    }

    /// Index of pixel `(y, 0)`'s centre in channel `ch`.
    #[inline]
    pub fn row_start(&self, ch: usize, y: usize) -> usize {
        (y + self.margin) * self.stride + ch * (self.w + 2 * self.margin) + self.margin
    }

    /// The `n` samples starting at `start + off` (an offset from a centre).
    #[inline]
    pub fn at(&self, start: usize, off: isize, n: usize) -> &[u8] {
        let s = (start as isize + off) as usize;
        &self.data[s..s + n]
    }
}

/// Deinterleave one source row into the `c` padded channel rows of `row`.
#[inline(always)]
fn pad_row(srow: &[u8], row: &mut [u8], c: usize, w: usize, margin: usize, border: Border) {
    let pw = w + 2 * margin;
    match c {
        1 => row[margin..margin + w].copy_from_slice(srow),
        3 => {
            let (r0, rest) = row.split_at_mut(pw);
            let (r1, r2) = rest.split_at_mut(pw);
            let (r0, r1, r2) = (
                &mut r0[margin..][..w],
                &mut r1[margin..][..w],
                &mut r2[margin..][..w],
            );
            for (((px, a), b), d) in srow.chunks_exact(3).zip(r0).zip(r1).zip(r2) {
                *a = px[0];
                *b = px[1];
                *d = px[2];
            }
        }
        _ => {
            for (x, px) in srow.chunks_exact(c).enumerate() {
                for (ch, &v) in px.iter().enumerate() {
                    row[ch * pw + margin + x] = v;
                }
            }
        }
    }
    if border == Border::Nearest {
        for prow in row.chunks_exact_mut(pw) {
            let (first, last) = (prow[margin], prow[margin + w - 1]);
            prow[..margin].fill(first);
            prow[margin + w..].fill(last);
        }
    }
}

fn pad_row_dispatch(srow: &[u8], row: &mut [u8], c: usize, w: usize, margin: usize, border: Border) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { pad_row_avx2(srow, row, c, w, margin, border) };
            return;
        }
    }
    pad_row(srow, row, c, w, margin, border);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pad_row_avx2(srow: &[u8], row: &mut [u8], c: usize, w: usize, margin: usize, border: Border) {
    pad_row(srow, row, c, w, margin, border);
}

/// Interleave `CK` code rows of `w` pixels (`codes[j·w ..]`) into `drow`,
/// through the label table when given.
#[inline(always)]
fn interleave<I: Code, O: Code, const CK: usize>(
    codes: &[I],
    drow: &mut [O],
    w: usize,
    table: Option<&[u16]>,
) {
    let planes: [&[I]; CK] = std::array::from_fn(|j| &codes[j * w..(j + 1) * w]);
    let drow = &mut drow[..w * CK];
    // Lets the compiler drop the bounds checks of `planes[j][x]`.
    for p in &planes {
        assert_eq!(p.len(), w);
    }
    match table {
        None => {
            for (x, px) in (0..w).zip(drow.chunks_exact_mut(CK)) {
                for j in 0..CK {
                    px[j] = O::from_u16(planes[j][x].to_u16());
                }
            }
        }
        Some(t) => {
            for (x, px) in (0..w).zip(drow.chunks_exact_mut(CK)) {
                for j in 0..CK {
                    px[j] = O::from_u16(t[planes[j][x].to_u16() as usize]);
                }
            }
        }
    }
}

/// All channels of output row `y`: kernel rows, label mapping, interleave.
#[inline(always)]
fn output_row<O: Code, K: RowKernel>(
    kern: &K,
    pad: &Padded,
    y: usize,
    table: Option<&[u16]>,
    codes: &mut [K::C],
    drow: &mut [O],
) {
    let w = pad.w;
    let k = kern.planes();
    codes.fill(K::C::default());
    for (ch, cc) in codes.chunks_exact_mut(k * w).enumerate() {
        kern.row(pad, pad.row_start(ch, y), cc);
    }
    match codes.len() / w {
        1 => interleave::<_, O, 1>(codes, drow, w, table),
        2 => interleave::<_, O, 2>(codes, drow, w, table),
        3 => interleave::<_, O, 3>(codes, drow, w, table),
        4 => interleave::<_, O, 4>(codes, drow, w, table),
        6 => interleave::<_, O, 6>(codes, drow, w, table),
        8 => interleave::<_, O, 8>(codes, drow, w, table),
        12 => interleave::<_, O, 12>(codes, drow, w, table),
        ck => {
            for (x, px) in drow.chunks_exact_mut(ck).enumerate() {
                for (j, o) in px.iter_mut().enumerate() {
                    let v = codes[j * w + x].to_u16();
                    *o = O::from_u16(table.map_or(v, |t| t[v as usize]));
                }
            }
        }
    }
}

#[inline]
fn output_row_dispatch<O: Code, K: RowKernel>(
    kern: &K,
    pad: &Padded,
    y: usize,
    table: Option<&[u16]>,
    codes: &mut [K::C],
    drow: &mut [O],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { output_row_avx2(kern, pad, y, table, codes, drow) };
            return;
        }
    }
    output_row(kern, pad, y, table, codes, drow);
}

/// [`output_row`] compiled with AVX2 enabled (the kernels' `row` methods
/// are `#[inline(always)]`, so their loops vectorise 256 bits wide).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn output_row_avx2<O: Code, K: RowKernel>(
    kern: &K,
    pad: &Padded,
    y: usize,
    table: Option<&[u16]>,
    codes: &mut [K::C],
    drow: &mut [O],
) {
    output_row(kern, pad, y, table, codes, drow);
}

/// A kernel computing the `k` code rows of one channel row.
pub(crate) trait RowKernel: Sync {
    /// The scratch code type (`u8` lanes vectorise twice as wide).
    type C: Code;
    /// Code planes per channel.
    fn planes(&self) -> usize;
    /// Fill `codes` (`planes() × w`, zeroed) for the row starting at
    /// `start` in the padded planes.
    fn row(&self, pad: &Padded, start: usize, codes: &mut [Self::C]);
}

/// Run `kern` over every row and channel of `pad`, mapping codes through
/// `table` (when given) into an `(H, W, C·K)` array.
pub(crate) fn run_kernel<O: Code, K: RowKernel>(pad: &Padded, kern: &K, table: Option<&[u16]>) -> Array3<O> {
    let (h, w, c) = (pad.h, pad.w, pad.c);
    let ck = c * kern.planes();
    let mut out = vec![O::default(); h * w * ck];
    for_each_dst_chunk(&mut out, w * ck, w, |rows, d| {
        // Plane j = ch·K + kk of the row at codes[j·w ..].
        let mut codes = vec![K::C::default(); ck * w];
        for (y, drow) in rows.zip(d.chunks_exact_mut(w * ck)) {
            output_row_dispatch(kern, pad, y, table, &mut codes, drow);
        }
    });
    Array3::from_shape_vec((h, w, ck), out).expect("the length matches the shape")
}

/// Check that a real parameter is finite and at least `low`.
pub(crate) fn finite_at_least(name: &'static str, v: f64, low: f64) -> Result<f64> {
    if !v.is_finite() || v < low {
        return Err(Error::param(
            name,
            format!("expected a finite number >= {low}, got {v}"),
        ));
    }
    Ok(v)
}
