//! Border rules and row helpers shared by the texture kernels.

use crate::error::{fmt_shape, Error, Result};
use ndarray::ArrayView3;

use super::Border;

/// A C-contiguous, non-empty image: `(data, h, w, c)`.
pub(crate) fn contiguous<'a>(
    image: &'a ArrayView3<'a, u8>,
) -> Result<(std::borrow::Cow<'a, [u8]>, usize, usize, usize)> {
    let (h, w, c) = image.dim();
    if h == 0 || w == 0 || c == 0 {
        return Err(Error::Empty {
            what: "image",
            shape: fmt_shape(image.shape()),
        });
    }
    let data = match image.as_slice() {
        Some(s) => std::borrow::Cow::Borrowed(s),
        None => std::borrow::Cow::Owned(image.iter().copied().collect()),
    };
    Ok((data, h, w, c))
}

/// Fill `out` with the padded rows `y0..y1` of channel `ch` (padded
/// coordinates: padded row `y` is image row `y − m`, padded column `x` is
/// image column `x − m`); each padded row has `w + 2m` samples.
#[allow(clippy::too_many_arguments)]
pub(crate) fn padded_rows<T: Copy + Default + From<u8>>(
    src: &[u8],
    h: usize,
    w: usize,
    c: usize,
    ch: usize,
    m: usize,
    rows: std::ops::Range<usize>,
    mode: Border,
    out: &mut [T],
) {
    let pw = w + 2 * m;
    for (line, y) in out.chunks_exact_mut(pw).zip(rows) {
        let iy = y as isize - m as isize;
        let inside = iy >= 0 && (iy as usize) < h;
        if !inside && mode == Border::Constant {
            line.fill(T::default());
            continue;
        }
        let iy = iy.clamp(0, h as isize - 1) as usize;
        let row = &src[iy * w * c..(iy + 1) * w * c];
        let (first, last) = (T::from(row[ch]), T::from(row[(w - 1) * c + ch]));
        let (edge_l, edge_r) = match mode {
            Border::Nearest => (first, last),
            Border::Constant => (T::default(), T::default()),
        };
        line[..m].fill(edge_l);
        line[m + w..].fill(edge_r);
        for (o, px) in line[m..m + w].iter_mut().zip(row.chunks_exact(c)) {
            *o = T::from(px[ch]);
        }
    }
}

/// Write `codes` (one row of plane `plane`) into an interleaved output row
/// of `planes` planes.
#[inline]
pub(crate) fn scatter<T: Copy>(codes: &[T], plane: usize, planes: usize, out_row: &mut [T]) {
    for (px, &v) in out_row.chunks_exact_mut(planes).zip(codes) {
        px[plane] = v;
    }
}

/// Call `$body(args)`, through its AVX2 build `$avx2(args)` when the CPU
/// has AVX2. Both builds run the same IEEE operations in the same order
/// (no fused multiply-add), so results are identical; AVX2 only widens
/// the vectors.
macro_rules! dispatch {
    ($body:path, $avx2:path, ($($arg:expr),*)) => {{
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
