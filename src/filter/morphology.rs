//! Binary erosion and dilation on bit-packed rows.
//!
//! Footprints of radius `r` (all symmetric, centred):
//! * [`Footprint::Square`] — the `(2r+1) × (2r+1)` square;
//! * [`Footprint::Cross`] — the plus of arms `r` (OpenCV's `MORPH_CROSS`
//!   of size `2r+1`);
//! * [`Footprint::Disk`] — `dy² + dx² ≤ r²` (`skimage.morphology.disk(r)`).
//!
//! **Border rule:** pixels outside the image never change the result: they
//! count as `true` for erosion and as `false` for dilation, applied again at
//! every iteration. This is the default of both `cv2.erode` / `cv2.dilate`
//! (`BORDER_CONSTANT` with `morphologyDefaultBorderValue()`) and
//! `skimage.morphology.erosion` / `dilation` with `mode="ignore"` (the
//! default of `binary_erosion` / `binary_dilation`, deprecated in 0.26),
//! so a mask that fills the image stays full under erosion.
//!
//! The mask is packed 64 pixels to a word. A horizontal segment of half
//! width `k` costs `O(log k)` word shifts per row (AND of a run of length
//! `L` by doubling); a vertical one `O(log k)` row ANDs; squares are the two
//! in sequence, crosses their intersection, disks the AND over `dy` of the
//! rows eroded by the disk's half width at `dy`. Dilation is the complement
//! of the erosion of the complement (the footprints are symmetric).

use crate::error::{fmt_shape, Error, Result};
use ndarray::{Array2, ArrayView2};

/// Shape of the structuring element.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Footprint {
    /// `(2r+1) × (2r+1)` square; radius 1 is the 3 × 3 square.
    #[default]
    Square,
    /// Plus with arms of `r` pixels; radius 1 is the 3 × 3 cross.
    Cross,
    /// Euclidean disk `dy² + dx² ≤ r²`.
    Disk,
}

/// Parameters of [`binary_erosion`] and [`binary_dilation`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MorphParams {
    /// Radius `r` of the footprint (0: the identity).
    pub radius: usize,
    /// See [`Footprint`].
    pub shape: Footprint,
    /// Times the operation is applied (at least 1).
    pub iterations: usize,
}

impl Default for MorphParams {
    fn default() -> Self {
        MorphParams {
            radius: 1,
            shape: Footprint::Square,
            iterations: 1,
        }
    }
}

/// A bit-packed mask: `words` per row, bit `x % 64` of word `x / 64`.
/// Bits beyond the width are kept at 1 (the outside, for erosion).
struct Bits {
    h: usize,
    w: usize,
    words: usize,
    data: Vec<u64>,
}

impl Bits {
    fn pad_mask(&self) -> u64 {
        let used = self.w % 64;
        if used == 0 {
            0
        } else {
            !0u64 << used
        }
    }

    fn row(&self, y: usize) -> &[u64] {
        &self.data[y * self.words..(y + 1) * self.words]
    }
}

const PACK: u64 = 0x0102_0408_1020_4080;

/// Pack 0 / 1 bytes, complemented when `invert`.
fn pack(m: &[u8], h: usize, w: usize, invert: bool) -> Bits {
    let words = w.div_ceil(64);
    let mut data = vec![0u64; h * words];
    let flip = if invert { !0u64 } else { 0 };
    let pad = if w % 64 == 0 { 0 } else { !0u64 << (w % 64) };
    for y in 0..h {
        let row = &m[y * w..(y + 1) * w];
        let out = &mut data[y * words..(y + 1) * words];
        for (k, o) in out.iter_mut().enumerate() {
            let seg = &row[k * 64..((k + 1) * 64).min(w)];
            let mut v = 0u64;
            let mut chunks = seg.chunks_exact(8);
            let mut shift = 0;
            for c in &mut chunks {
                let b = u64::from_le_bytes(c.try_into().expect("8 bytes"));
                v |= (b.wrapping_mul(PACK) >> 56) << shift;
                shift += 8;
            }
            for (j, &b) in chunks.remainder().iter().enumerate() {
                v |= (b as u64) << (shift + j);
            }
            *o = v ^ flip;
        }
        out[words - 1] |= pad;
    }
    Bits { h, w, words, data }
}

/// Expand bit `j` of a byte to byte `j` of a word.
const fn unpack_table() -> [u64; 256] {
    let mut t = [0u64; 256];
    let mut b = 0;
    while b < 256 {
        let mut v = 0u64;
        let mut j = 0;
        while j < 8 {
            if b & (1 << j) != 0 {
                v |= 1u64 << (8 * j);
            }
            j += 1;
        }
        t[b] = v;
        b += 1;
    }
    t
}
static UNPACK: [u64; 256] = unpack_table();

/// Unpack to 0 / 1 bytes, complemented when `invert`.
fn unpack(b: &Bits, invert: bool) -> Vec<bool> {
    let (h, w) = (b.h, b.w);
    let mut out = vec![false; h * w];
    // SAFETY: only 0 and 1 are written, valid `bool`s.
    let bytes: &mut [u8] = unsafe { std::slice::from_raw_parts_mut(out.as_mut_ptr() as *mut u8, out.len()) };
    let flip = if invert { !0u64 } else { 0 };
    for y in 0..h {
        let row = b.row(y);
        let dst = &mut bytes[y * w..(y + 1) * w];
        for (k, chunk) in dst.chunks_mut(64).enumerate() {
            let v = row[k] ^ flip;
            let mut sub = chunk.chunks_exact_mut(8);
            let mut shift = 0;
            for c in &mut sub {
                c.copy_from_slice(&UNPACK[((v >> shift) & 0xff) as usize].to_le_bytes());
                shift += 8;
            }
            for (j, c) in sub.into_remainder().iter_mut().enumerate() {
                *c = ((v >> (shift + j)) & 1) as u8;
            }
        }
    }
    out
}

/// `dst[x] = src[x + d]` (bits past the end read as 1).
#[inline]
fn shr_into(dst: &mut [u64], src: &[u64], d: usize) {
    let n = src.len();
    let (q, s) = (d / 64, d % 64);
    for i in 0..n {
        let lo = if i + q < n { src[i + q] } else { !0 };
        let v = if s == 0 {
            lo
        } else {
            let hi = if i + q + 1 < n { src[i + q + 1] } else { !0 };
            (lo >> s) | (hi << (64 - s))
        };
        dst[i] = v;
    }
}

/// `row[x] &= row[x − d]` style shift: `dst[x] = src[x − d]` (bits before
/// the start read as 1).
#[inline]
fn shl_into(dst: &mut [u64], src: &[u64], d: usize) {
    let n = src.len();
    let (q, s) = (d / 64, d % 64);
    for i in 0..n {
        let hi = if i >= q { src[i - q] } else { !0 };
        let v = if s == 0 {
            hi
        } else {
            let lo = if i > q { src[i - q - 1] } else { !0 };
            (hi << s) | (lo >> (64 - s))
        };
        dst[i] = v;
    }
}

/// `a[x] = AND a[x + j·dir] for j in 0..len` (direction and fill given by
/// `shift`), by doubling.
fn and_run(a: &mut [u64], tmp: &mut [u64], len: usize, shift: fn(&mut [u64], &[u64], usize)) {
    let mut have = 1usize;
    let mut and = |a: &mut [u64], d: usize| {
        shift(tmp, a, d);
        for (r, t) in a.iter_mut().zip(tmp.iter()) {
            *r &= *t;
        }
    };
    while 2 * have <= len {
        and(a, have);
        have *= 2;
    }
    if have < len {
        and(a, len - have);
    }
}

/// Erode one row by the horizontal segment `[−k, k]` (outside = 1).
fn erode_row(row: &mut [u64], k: usize, tmp: &mut Vec<u64>, pad: u64) {
    if k == 0 {
        return;
    }
    let n = row.len();
    tmp.resize(n, 0);
    if k == 1 {
        // x-1, x, x+1 directly.
        let mut prev_hi = !0u64;
        for i in 0..n {
            let cur = row[i];
            let next = if i + 1 < n { row[i + 1] } else { !0 };
            let left = (cur << 1) | (prev_hi >> 63);
            let right = (cur >> 1) | (next << 63);
            prev_hi = cur;
            tmp[i] = cur & left & right;
        }
        row.copy_from_slice(tmp);
    } else {
        // out(x) = AND row[x .. x + k] & AND row[x − k .. x], each run of
        // length k + 1 by doubling (outside bits read as 1 on both sides).
        let mut right = row.to_vec();
        and_run(&mut right, tmp, k + 1, shr_into);
        and_run(row, tmp, k + 1, shl_into);
        for (r, t) in row.iter_mut().zip(&right) {
            *r &= *t;
        }
    }
    row[n - 1] |= pad;
}

/// Erode every row horizontally by `[−k, k]`.
fn erode_h(b: &mut Bits, k: usize) {
    if k == 0 {
        return;
    }
    let pad = b.pad_mask();
    let words = b.words;
    let mut tmp = Vec::with_capacity(words);
    for row in b.data.chunks_exact_mut(words) {
        erode_row(row, k, &mut tmp, pad);
    }
}

/// `out[y] = AND src[y + d] for d in −k..=k` (rows outside = all ones).
fn erode_v(b: &Bits, k: usize) -> Vec<u64> {
    let (h, words) = (b.h, b.words);
    if k == 0 {
        return b.data.clone();
    }
    if k <= 2 {
        let mut out = vec![!0u64; h * words];
        for y in 0..h {
            let o = &mut out[y * words..(y + 1) * words];
            for yy in y.saturating_sub(k)..(y + k + 1).min(h) {
                for (a, s) in o.iter_mut().zip(b.row(yy)) {
                    *a &= *s;
                }
            }
        }
        return out;
    }
    // out[y] = AND rows y .. y + k & AND rows y − k .. y, each run of k + 1
    // rows by doubling (rows outside are ones).
    let run = |up: bool| {
        let mut r = b.data.clone();
        let and_shift = |r: &mut Vec<u64>, d: usize| {
            if d >= h {
                return;
            }
            if up {
                // r[y] &= r[y − d], decreasing y reads rows not yet updated.
                for y in (d..h).rev() {
                    let (a, c) = r.split_at_mut(y * words);
                    for (x, s) in c[..words]
                        .iter_mut()
                        .zip(&a[(y - d) * words..(y - d + 1) * words])
                    {
                        *x &= *s;
                    }
                }
            } else {
                // r[y] &= r[y + d], increasing y reads rows not yet updated.
                for y in 0..h - d {
                    let (a, c) = r.split_at_mut((y + d) * words);
                    for (x, s) in a[y * words..(y + 1) * words].iter_mut().zip(&c[..words]) {
                        *x &= *s;
                    }
                }
            }
        };
        let len = k + 1;
        let mut have = 1usize;
        while 2 * have <= len {
            and_shift(&mut r, have);
            have *= 2;
        }
        if have < len {
            and_shift(&mut r, len - have);
        }
        r
    };
    let down = run(false);
    let mut out = run(true);
    for (a, s) in out.iter_mut().zip(&down) {
        *a &= *s;
    }
    out
}

/// Half width of the disk of radius `r` at row offset `dy`.
fn disk_half_width(r: usize, dy: usize) -> usize {
    let t = r * r - dy * dy;
    let mut k = (t as f64).sqrt() as usize;
    while k * k > t {
        k -= 1;
    }
    while (k + 1) * (k + 1) <= t {
        k += 1;
    }
    k
}

/// One erosion by the footprint (outside = 1).
fn erode_once(b: &mut Bits, radius: usize, shape: Footprint) {
    if radius == 0 {
        return;
    }
    let (h, words) = (b.h, b.words);
    match shape {
        Footprint::Square => {
            erode_h(b, radius);
            b.data = erode_v(b, radius);
        }
        Footprint::Cross => {
            let v = erode_v(b, radius);
            erode_h(b, radius);
            for (a, s) in b.data.iter_mut().zip(&v) {
                *a &= *s;
            }
        }
        Footprint::Disk => {
            // Rows eroded by each half width that occurs.
            let widths: Vec<usize> = (0..=radius).map(|dy| disk_half_width(radius, dy)).collect();
            let mut eroded: Vec<Option<Vec<u64>>> = vec![None; radius + 1];
            let pad = b.pad_mask();
            let mut tmp = Vec::with_capacity(words);
            for &k in &widths {
                if eroded[k].is_none() {
                    let mut d = b.data.clone();
                    for row in d.chunks_exact_mut(words) {
                        erode_row(row, k, &mut tmp, pad);
                    }
                    eroded[k] = Some(d);
                }
            }
            let mut out = vec![!0u64; h * words];
            for y in 0..h {
                let o = &mut out[y * words..(y + 1) * words];
                for yy in y.saturating_sub(radius)..(y + radius + 1).min(h) {
                    let dy = yy.abs_diff(y);
                    let e = eroded[widths[dy]].as_ref().expect("computed above");
                    for (a, s) in o.iter_mut().zip(&e[yy * words..(yy + 1) * words]) {
                        *a &= *s;
                    }
                }
            }
            b.data = out;
        }
    }
}

fn check(mask: &ArrayView2<'_, bool>, p: &MorphParams) -> Result<()> {
    let (h, w) = mask.dim();
    if h == 0 || w == 0 {
        return Err(Error::Empty {
            what: "mask",
            shape: fmt_shape(mask.shape()),
        });
    }
    if p.iterations == 0 {
        return Err(Error::param("iterations", "must be at least 1"));
    }
    Ok(())
}

/// Erosion (`dilate = false`) or dilation of a mask by `p`.
fn morph(mask: ArrayView2<'_, bool>, p: &MorphParams, dilate: bool) -> Result<Array2<bool>> {
    check(&mask, p)?;
    let (h, w) = mask.dim();
    let m = mask.as_standard_layout();
    let s = m.as_slice().expect("standard layout");
    // SAFETY: `bool` is one byte holding 0 or 1.
    let bytes = unsafe { std::slice::from_raw_parts(s.as_ptr() as *const u8, s.len()) };
    let mut b = pack(bytes, h, w, dilate);
    // From h + w (beyond the diagonal) on, every footprint covers the
    // whole image: bound the work.
    let radius = p.radius.min(h + w);
    for _ in 0..p.iterations {
        erode_once(&mut b, radius, p.shape);
    }
    Ok(Array2::from_shape_vec((h, w), unpack(&b, dilate)).expect("h × w"))
}

/// Complement a packed mask in place, the padding bits kept at 1 (the
/// outside): the erosion of the complement is then the dilation.
fn complement(b: &mut Bits) {
    let pad = b.pad_mask();
    let words = b.words;
    for row in b.data.chunks_exact_mut(words) {
        for v in row.iter_mut() {
            *v = !*v;
        }
        row[words - 1] |= pad;
    }
}

/// Opening by a disk of radius `opening`, then dilation by a disk of radius
/// `dilation` (either 0: skipped), of an unchecked `h × w` mask, packed once
/// and unpacked once: the result of `binary_dilation(binary_dilation(
/// binary_erosion(m, o), o), d)` with disks, for the fusion engine.
pub(crate) fn open_then_dilate(
    mask: &[bool],
    h: usize,
    w: usize,
    opening: usize,
    dilation: usize,
) -> Vec<bool> {
    // SAFETY: `bool` is one byte holding 0 or 1.
    let bytes = unsafe { std::slice::from_raw_parts(mask.as_ptr() as *const u8, mask.len()) };
    let mut b = pack(bytes, h, w, false);
    let mut inverted = false;
    if opening > 0 {
        let r = opening.min(h + w);
        erode_once(&mut b, r, Footprint::Disk);
        complement(&mut b);
        erode_once(&mut b, r, Footprint::Disk);
        inverted = true;
    }
    if dilation > 0 {
        if !inverted {
            complement(&mut b);
            inverted = true;
        }
        erode_once(&mut b, dilation.min(h + w), Footprint::Disk);
    }
    unpack(&b, inverted)
}

/// Binary erosion: a pixel stays `true` when the footprint centred on it
/// covers only `true` pixels (or pixels outside the image).
///
/// # Arguments
/// * `mask` — `(rows, cols)` booleans.
/// * `p` — radius, footprint and iterations (see [`MorphParams`]).
///
/// Identical to `cv2.erode(mask, kernel, iterations=p.iterations)` with the
/// default border and to `skimage.morphology.erosion(mask, footprint,
/// mode="ignore")` (applied
/// `iterations` times); see the module notes for the border rule.
///
/// # Errors
/// [`Error::Empty`] for a mask without pixels, [`Error::Parameter`] for
/// zero iterations.
///
/// # Example
/// ```
/// use ndarray::array;
/// use chromaseg::filter::{binary_erosion, MorphParams};
/// let m = array![[true, true, true, false], [true, true, true, false], [true, true, true, false]];
/// let e = binary_erosion(m.view(), &MorphParams::default()).unwrap();
/// // The image border does not erode; the column of false pixels does.
/// assert_eq!(e, array![[true, true, false, false], [true, true, false, false], [true, true, false, false]]);
/// ```
pub fn binary_erosion(mask: ArrayView2<'_, bool>, p: &MorphParams) -> Result<Array2<bool>> {
    morph(mask, p, false)
}

/// Binary dilation: a pixel becomes `true` when the footprint centred on
/// it covers a `true` pixel. Pixels outside the image count as `false`.
///
/// Identical to `cv2.dilate` with the default border and to
/// `skimage.morphology.dilation(mask, footprint, mode="ignore")`.
///
/// # Errors
/// As [`binary_erosion`].
///
/// # Example
/// ```
/// use ndarray::array;
/// use chromaseg::filter::{binary_dilation, Footprint, MorphParams};
/// let mut m = ndarray::Array2::from_elem((3, 3), false);
/// m[[1, 1]] = true;
/// let p = MorphParams { shape: Footprint::Cross, ..Default::default() };
/// let d = binary_dilation(m.view(), &p).unwrap();
/// assert_eq!(d, array![[false, true, false], [true, true, true], [false, true, false]]);
/// ```
pub fn binary_dilation(mask: ArrayView2<'_, bool>, p: &MorphParams) -> Result<Array2<bool>> {
    morph(mask, p, true)
}

/// The band around a region's boundary: `dilate(mask, outer) AND NOT
/// erode(mask, inner)`, both with footprint `shape` (one iteration of the
/// given radius; for squares radius `r` equals `r` iterations of 3 × 3).
///
/// This is the grey-regions paper's area of interest in which edges of the
/// instrument are searched (its Fig. 1 "erosion" and "dilation", 2
/// iterations). With the border rule of [`binary_erosion`], the image
/// border is not a region boundary: a mask filling the image has an empty
/// band.
///
/// # Errors
/// [`Error::Empty`] for a mask without pixels.
///
/// # Example
/// ```
/// use chromaseg::filter::{boundary_band, Footprint};
/// let mut m = ndarray::Array2::from_elem((1, 9), false);
/// for x in 0..5 { m[[0, x]] = true; }
/// let b = boundary_band(m.view(), 1, 2, Footprint::Square).unwrap();
/// assert_eq!(b.row(0).to_vec(), vec![false, false, false, false, true, true, true, false, false]);
/// ```
pub fn boundary_band(
    mask: ArrayView2<'_, bool>,
    inner: usize,
    outer: usize,
    shape: Footprint,
) -> Result<Array2<bool>> {
    let p = |radius| MorphParams {
        radius,
        shape,
        iterations: 1,
    };
    let d = binary_dilation(mask, &p(outer))?;
    let e = binary_erosion(mask, &p(inner))?;
    Ok(ndarray::Zip::from(&d).and(&e).map_collect(|&a, &b| a && !b))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn footprint(r: usize, shape: Footprint) -> Vec<(i64, i64)> {
        let r = r as i64;
        let mut v = vec![];
        for dy in -r..=r {
            for dx in -r..=r {
                let ok = match shape {
                    Footprint::Square => true,
                    Footprint::Cross => dy == 0 || dx == 0,
                    Footprint::Disk => dy * dy + dx * dx <= r * r,
                };
                if ok {
                    v.push((dy, dx));
                }
            }
        }
        v
    }

    fn brute(m: &Array2<bool>, r: usize, shape: Footprint, dilate: bool) -> Array2<bool> {
        let (h, w) = m.dim();
        let fp = footprint(r, shape);
        Array2::from_shape_fn((h, w), |(y, x)| {
            let mut acc = !dilate;
            for &(dy, dx) in &fp {
                let (yy, xx) = (y as i64 + dy, x as i64 + dx);
                if yy < 0 || xx < 0 || yy >= h as i64 || xx >= w as i64 {
                    continue;
                }
                let v = m[[yy as usize, xx as usize]];
                if dilate {
                    acc |= v;
                } else {
                    acc &= v;
                }
            }
            acc
        })
    }

    #[test]
    fn matches_brute_force() {
        let mut s = 99u64;
        for (h, w) in [(1, 1), (1, 70), (70, 1), (13, 64), (29, 130), (40, 63)] {
            let m = Array2::from_shape_fn((h, w), |_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 33) % 100) < 75
            });
            for shape in [Footprint::Square, Footprint::Cross, Footprint::Disk] {
                for r in [0usize, 1, 2, 3, 5, 8, 70] {
                    let p = MorphParams {
                        radius: r,
                        shape,
                        iterations: 1,
                    };
                    assert_eq!(
                        binary_erosion(m.view(), &p).unwrap(),
                        brute(&m, r, shape, false),
                        "{h}x{w} {shape:?} r{r}"
                    );
                    assert_eq!(
                        binary_dilation(m.view(), &p).unwrap(),
                        brute(&m, r, shape, true),
                        "{h}x{w} {shape:?} r{r} dil"
                    );
                }
            }
        }
    }
}
