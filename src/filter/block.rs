//! Block reductions: an image or a mask reduced by an integer factor, for
//! stages that run on a coarser grid (the instrument pipeline's region
//! growing).

use crate::error::{Error, Result};
use crate::parallel::for_each_dst_chunk;
use crate::sample::Sample;
use ndarray::{Array2, Array3, ArrayView2, ArrayView3};

fn check_factor(k: usize, h: usize, w: usize) -> Result<(usize, usize)> {
    if k == 0 {
        return Err(Error::param("factor", "must be >= 1"));
    }
    let (bh, bw) = (h / k, w / k);
    if bh == 0 || bw == 0 {
        return Err(Error::param(
            "factor",
            format!("{k} is larger than the image ({h}x{w})"),
        ));
    }
    Ok((bh, bw))
}

/// Number of true pixels in each `k × k` block of a mask (the image cropped
/// to a multiple of `k`).
///
/// ```
/// let m = ndarray::array![[true, true, false], [true, false, false]];
/// let c = chromaseg::filter::block_counts(m.view(), 2).unwrap();
/// assert_eq!(c, ndarray::array![[3u16]]);
/// ```
///
/// # Errors
/// [`Error::Parameter`] when `k` is 0, larger than the image, or above 255
/// (the count would overflow `u16`).
pub fn block_counts(mask: ArrayView2<'_, bool>, k: usize) -> Result<Array2<u16>> {
    let (h, w) = mask.dim();
    if k > 255 {
        return Err(Error::param("factor", format!("must be <= 255, got {k}")));
    }
    let (bh, bw) = check_factor(k, h, w)?;
    let m = mask.as_standard_layout();
    let ms = m.as_slice().expect("standard layout");
    let mut out = Array2::<u16>::zeros((bh, bw));
    let os = out.as_slice_mut().expect("fresh");
    for_each_dst_chunk(os, bw, bw * k, |rows, dst| {
        for (i, by) in rows.enumerate() {
            let o = &mut dst[i * bw..(i + 1) * bw];
            for dy in 0..k {
                let row = &ms[(by * k + dy) * w..(by * k + dy) * w + bw * k];
                for (bx, chunk) in row.chunks_exact(k).enumerate() {
                    o[bx] += chunk.iter().filter(|&&v| v).count() as u16;
                }
            }
        }
    });
    Ok(out)
}

/// The opponent colour image of the instrument pipeline's region growing,
/// averaged over `k × k` blocks: per block the mean R, G, B on the 8-bit
/// scale, then (I/2, R − (G + B)/2, √3/2·(G − B)) with I = (R + G + B)/3,
/// mapped to [0, 1] by the common affine map x / 512 + 1/2 (so Euclidean
/// distances keep their ratios). The map is linear, so it commutes with the
/// block mean.
///
/// ```
/// let img = ndarray::Array3::<u8>::from_elem((2, 2, 3), 100);
/// let o = chromaseg::filter::opponent_blocks(img.view(), 2).unwrap();
/// assert!((o[[0, 0, 0]] - (50.0 / 512.0 + 0.5)).abs() < 1e-6);
/// assert!((o[[0, 0, 1]] - 0.5).abs() < 1e-6);
/// ```
///
/// # Errors
/// [`Error::Channels`] unless 3 channels, [`Error::Parameter`] for a bad
/// `k`, bad float samples.
pub fn opponent_blocks<T: Sample>(src: ArrayView3<'_, T>, k: usize) -> Result<Array3<f32>> {
    let img = crate::color::rgb_input_pub(&src)?;
    let (h, w, _) = img.dim();
    let (bh, bw) = check_factor(k, h, w)?;
    let s = img.as_slice().expect("standard layout");
    let mut out = Array3::<f32>::zeros((bh, bw, 3));
    let os = out.as_slice_mut().expect("fresh");
    let scale = (255.0 / T::FULL) / (k * k) as f64;
    const HALF_SQRT3: f64 = 0.866_025_403_784_438_6;
    for_each_dst_chunk(os, 3 * bw, bw * k, |rows, dst| {
        let mut acc = vec![0.0f64; 3 * bw];
        for (i, by) in rows.enumerate() {
            acc.iter_mut().for_each(|v| *v = 0.0);
            for dy in 0..k {
                let row = &s[(by * k + dy) * w * 3..((by * k + dy) * w + bw * k) * 3];
                for (bx, chunk) in row.chunks_exact(3 * k).enumerate() {
                    let a = &mut acc[3 * bx..3 * bx + 3];
                    for p in chunk.chunks_exact(3) {
                        a[0] += p[0].to_f64();
                        a[1] += p[1].to_f64();
                        a[2] += p[2].to_f64();
                    }
                }
            }
            let o = &mut dst[i * 3 * bw..(i + 1) * 3 * bw];
            for bx in 0..bw {
                let (r, g, b) = (
                    acc[3 * bx] * scale,
                    acc[3 * bx + 1] * scale,
                    acc[3 * bx + 2] * scale,
                );
                let v = [(r + g + b) / 6.0, r - 0.5 * (g + b), HALF_SQRT3 * (g - b)];
                for c in 0..3 {
                    o[3 * bx + c] = (v[c] / 512.0 + 0.5) as f32;
                }
            }
        }
    });
    Ok(out)
}
