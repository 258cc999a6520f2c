//! Image files: decoding (PNG, JPEG, TIFF) and PNG encoding through the
//! `image` crate.

use crate::error::{fmt_shape, Error, Result};
use image::{DynamicImage, ImageReader};
use ndarray::{Array3, ArrayView3};
use std::path::Path;

/// A decoded image: samples in row-major `(rows, cols, channels)` order.
#[derive(Debug, Clone, PartialEq)]
pub enum Decoded {
    /// 8-bit samples.
    U8(Array3<u8>),
    /// 16-bit samples.
    U16(Array3<u16>),
    /// 32-bit float samples (float TIFF), as stored.
    F32(Array3<f32>),
}

impl Decoded {
    /// `(rows, cols, channels)`.
    pub fn dim(&self) -> (usize, usize, usize) {
        match self {
            Decoded::U8(a) => a.dim(),
            Decoded::U16(a) => a.dim(),
            Decoded::F32(a) => a.dim(),
        }
    }
}

fn io_error(path: &Path, e: std::io::Error) -> Error {
    Error::Io {
        path: path.display().to_string(),
        kind: e.kind(),
        message: e.to_string(),
    }
}

fn decode_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Decode {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Bounds on what reading one file may cost, checked before anything is
/// allocated for the pixels (a decompression-bomb guard in the spirit of
/// Pillow's `MAX_IMAGE_PIXELS`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadLimits {
    /// Largest accepted `width × height`; `None` accepts any size.
    pub max_pixels: Option<u64>,
    /// Most bytes read from a file that is not a regular file (a pipe, a
    /// device such as `/dev/zero`), whose size is not known in advance.
    pub max_stream_bytes: u64,
}

impl ReadLimits {
    /// The default pixel limit: 2²⁶ = 67 108 864 pixels (e.g. 8192 × 8192),
    /// at most 512 MiB of 16-bit RGBA samples.
    pub const DEFAULT_MAX_PIXELS: u64 = 1 << 26;
    /// Bytes allowed per pixel of the pixel limit for the decoded samples
    /// (16-bit RGBA); float TIFFs of four channels reach half the pixels.
    pub const BYTES_PER_PIXEL: u64 = 8;
    /// The default read limit for non-regular files: 256 MiB.
    pub const DEFAULT_MAX_STREAM_BYTES: u64 = 256 << 20;
}

impl Default for ReadLimits {
    fn default() -> Self {
        ReadLimits {
            max_pixels: Some(Self::DEFAULT_MAX_PIXELS),
            max_stream_bytes: Self::DEFAULT_MAX_STREAM_BYTES,
        }
    }
}

fn too_large(path: &Path, message: String) -> Error {
    Error::TooLarge {
        path: path.display().to_string(),
        message,
    }
}

/// Read a whole file, refusing a non-regular file (pipe, device) longer
/// than `max_stream_bytes`.
fn read_bounded(path: &Path, max_stream_bytes: u64) -> Result<Vec<u8>> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
    let meta = file.metadata().map_err(|e| io_error(path, e))?;
    if meta.is_dir() {
        return Err(io_error(
            path,
            std::io::Error::from(std::io::ErrorKind::IsADirectory),
        ));
    }
    let mut bytes = Vec::new();
    if meta.is_file() {
        bytes.reserve(meta.len().min(1 << 30) as usize);
        (&file).read_to_end(&mut bytes).map_err(|e| io_error(path, e))?;
        return Ok(bytes);
    }
    (&file)
        .take(max_stream_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| io_error(path, e))?;
    if bytes.len() as u64 > max_stream_bytes {
        return Err(too_large(
            path,
            format!("not a regular file and longer than the {max_stream_bytes}-byte limit for streams"),
        ));
    }
    Ok(bytes)
}

/// Decode an image file, keeping its channels (1 grey, 2 grey + alpha,
/// 3 RGB, 4 RGBA) and its sample depth (8 or 16 bit, or 32-bit float),
/// within the default [`ReadLimits`].
///
/// The format is recognised from the file's content, not its name. The whole
/// file is read and decoded; a truncated or corrupt file is an error, never a
/// partial image.
///
/// # Errors
/// [`Error::Io`] if the file cannot be read, [`Error::Decode`] if it is not a
/// PNG, JPEG or TIFF image or is damaged, [`Error::TooLarge`] if it exceeds
/// the limits.
pub fn read_image(path: &Path) -> Result<Decoded> {
    read_image_with(path, &ReadLimits::default())
}

/// [`read_image`] with explicit limits.
///
/// # Errors
/// As [`read_image`].
pub fn read_image_with(path: &Path, limits: &ReadLimits) -> Result<Decoded> {
    let bytes = read_bounded(path, limits.max_stream_bytes)?;
    decode_bytes_with(&bytes, path, limits)
}

/// Decode an image held in memory (see [`read_image`]); `path` names it in
/// error messages.
///
/// # Errors
/// [`Error::Decode`] and [`Error::TooLarge`] as in [`read_image`].
pub fn decode_bytes(bytes: &[u8], path: &Path) -> Result<Decoded> {
    decode_bytes_with(bytes, path, &ReadLimits::default())
}

/// [`decode_bytes`] with explicit limits. The header's declared size is
/// checked against `limits` before the decoder allocates the pixels, and the
/// decoder's own allocation limit is set to the same bound.
///
/// # Errors
/// As [`decode_bytes`].
pub fn decode_bytes_with(bytes: &[u8], path: &Path, limits: &ReadLimits) -> Result<Decoded> {
    let mut reader = ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| io_error(path, e))?;
    if reader.format().is_none() {
        return Err(decode_error(
            path,
            "unrecognised file format (expected PNG, JPEG or TIFF)",
        ));
    }
    if reader.format() == Some(image::ImageFormat::Jpeg) && !jpeg_is_complete(bytes) {
        // The JPEG decoder pads a truncated entropy-coded stream with grey
        // instead of failing; a partial image is never what a caller wants.
        return Err(decode_error(
            path,
            "truncated JPEG (no end-of-image marker after the scan data)",
        ));
    }
    let mut decoder_limits = image::Limits::no_limits();
    if let Some(max) = limits.max_pixels {
        let side = u32::try_from(max).unwrap_or(u32::MAX);
        decoder_limits.max_image_width = Some(side);
        decoder_limits.max_image_height = Some(side);
        decoder_limits.max_alloc = Some(max.saturating_mul(ReadLimits::BYTES_PER_PIXEL));
    }
    reader.limits(decoder_limits);
    // Pixels are returned as stored: no EXIF orientation is applied.
    let decoder = reader.into_decoder().map_err(|e| limit_or_decode(path, e))?;
    let (w, h) = image::ImageDecoder::dimensions(&decoder);
    let pixels = u64::from(w) * u64::from(h);
    if let Some(max) = limits.max_pixels {
        let bytes_needed = image::ImageDecoder::total_bytes(&decoder);
        let max_bytes = max.saturating_mul(ReadLimits::BYTES_PER_PIXEL);
        if pixels > max || bytes_needed > max_bytes {
            return Err(too_large(
                path,
                format!(
                    "the file declares {w}x{h} = {pixels} pixels ({bytes_needed} bytes decoded); the limit is \
                     max_pixels = {max} ({max_bytes} bytes)"
                ),
            ));
        }
    }
    let img = DynamicImage::from_decoder(decoder).map_err(|e| limit_or_decode(path, e))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let shape = |c: usize| (h, w, c);
    let arr = |v: Vec<u8>, c| Array3::from_shape_vec(shape(c), v).map(Decoded::U8);
    let arr16 = |v: Vec<u16>, c| Array3::from_shape_vec(shape(c), v).map(Decoded::U16);
    let arrf = |v: Vec<f32>, c| Array3::from_shape_vec(shape(c), v).map(Decoded::F32);
    let out = match img {
        DynamicImage::ImageLuma8(b) => arr(b.into_raw(), 1),
        DynamicImage::ImageLumaA8(b) => arr(b.into_raw(), 2),
        DynamicImage::ImageRgb8(b) => arr(b.into_raw(), 3),
        DynamicImage::ImageRgba8(b) => arr(b.into_raw(), 4),
        DynamicImage::ImageLuma16(b) => arr16(b.into_raw(), 1),
        DynamicImage::ImageLumaA16(b) => arr16(b.into_raw(), 2),
        DynamicImage::ImageRgb16(b) => arr16(b.into_raw(), 3),
        DynamicImage::ImageRgba16(b) => arr16(b.into_raw(), 4),
        DynamicImage::ImageRgb32F(b) => arrf(b.into_raw(), 3),
        DynamicImage::ImageRgba32F(b) => arrf(b.into_raw(), 4),
        other => arrf(other.into_rgb32f().into_raw(), 3),
    };
    out.map_err(|e| decode_error(path, e))
}

/// A decoder's limit error is [`Error::TooLarge`]; anything else a decode
/// error.
fn limit_or_decode(path: &Path, e: image::ImageError) -> Error {
    match e {
        image::ImageError::Limits(l) => too_large(path, format!("decoder limit exceeded: {l}")),
        other => decode_error(path, other),
    }
}

/// Whether a JPEG stream reaches its end-of-image marker: walk the marker
/// segments from SOI, skip entropy-coded data after each SOS (where `FF 00`
/// is a stuffed byte and `FF D0`–`FF D7` are restart markers), and stop at
/// EOI. Bytes after EOI are allowed.
fn jpeg_is_complete(b: &[u8]) -> bool {
    if b.len() < 4 || b[0] != 0xFF || b[1] != 0xD8 {
        return false;
    }
    let mut i = 2;
    loop {
        // Find the next marker (fill bytes FF may repeat).
        while i < b.len() && b[i] != 0xFF {
            i += 1;
        }
        while i < b.len() && b[i] == 0xFF {
            i += 1;
        }
        let Some(&marker) = b.get(i) else { return false };
        i += 1;
        match marker {
            0xD9 => return true,
            0x01 | 0xD0..=0xD7 => continue,
            _ => {}
        }
        let (Some(&hi), Some(&lo)) = (b.get(i), b.get(i + 1)) else {
            return false;
        };
        let len = ((hi as usize) << 8) | lo as usize;
        if len < 2 || i + len > b.len() {
            return false;
        }
        i += len;
        if marker == 0xDA {
            // Entropy-coded data runs to the next marker that is neither a
            // stuffed zero nor a restart marker.
            loop {
                while i < b.len() && b[i] != 0xFF {
                    i += 1;
                }
                let Some(&next) = b.get(i + 1) else { return false };
                if next == 0x00 || (0xD0..=0xD7).contains(&next) || next == 0xFF {
                    i += if next == 0xFF { 1 } else { 2 };
                    continue;
                }
                break;
            }
        }
    }
}

/// Encode an 8- or 16-bit image as PNG and write it to `path`.
///
/// `img` has 1 (grey), 2 (grey + alpha), 3 (RGB) or 4 (RGBA) channels.
///
/// # Errors
/// [`Error::Channels`] for another channel count, [`Error::Empty`] for an
/// empty image, [`Error::Encode`] / [`Error::Io`] if encoding or writing fails.
pub fn write_png<T: PngSample>(path: &Path, img: ArrayView3<'_, T>) -> Result<()> {
    let (h, w, c) = img.dim();
    if h == 0 || w == 0 {
        return Err(Error::Empty {
            what: "image",
            shape: fmt_shape(img.shape()),
        });
    }
    let color = T::color_type(c).ok_or_else(|| Error::Channels {
        what: "image",
        expected: "1, 2, 3 or 4".into(),
        got: c,
    })?;
    if w > u32::MAX as usize || h > u32::MAX as usize {
        return Err(Error::Unsupported(format!(
            "image too large for PNG: {}",
            fmt_shape(img.shape())
        )));
    }
    let std = img.as_standard_layout();
    let bytes = T::to_bytes(std.as_slice().expect("standard layout"));
    let file = std::fs::File::create(path).map_err(|e| io_error(path, e))?;
    let writer = std::io::BufWriter::new(file);
    let encoder = image::codecs::png::PngEncoder::new(writer);
    image::ImageEncoder::write_image(encoder, &bytes, w as u32, h as u32, color).map_err(|e| Error::Encode {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

/// Sample types that PNG can store.
pub trait PngSample: Copy + 'static {
    /// The PNG colour type for `channels` channels of this sample type.
    fn color_type(channels: usize) -> Option<image::ExtendedColorType>;
    /// Samples as bytes in the encoder's expected (native) order.
    fn to_bytes(s: &[Self]) -> std::borrow::Cow<'_, [u8]>;
}

impl PngSample for u8 {
    fn color_type(c: usize) -> Option<image::ExtendedColorType> {
        use image::ExtendedColorType as E;
        [E::L8, E::La8, E::Rgb8, E::Rgba8].get(c.wrapping_sub(1)).copied()
    }
    fn to_bytes(s: &[u8]) -> std::borrow::Cow<'_, [u8]> {
        std::borrow::Cow::Borrowed(s)
    }
}

impl PngSample for u16 {
    fn color_type(c: usize) -> Option<image::ExtendedColorType> {
        use image::ExtendedColorType as E;
        [E::L16, E::La16, E::Rgb16, E::Rgba16]
            .get(c.wrapping_sub(1))
            .copied()
    }
    fn to_bytes(s: &[u16]) -> std::borrow::Cow<'_, [u8]> {
        std::borrow::Cow::Owned(s.iter().flat_map(|v| v.to_ne_bytes()).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trip_8_and_16_bit() {
        let dir = std::env::temp_dir().join(format!("chromaseg-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = Array3::from_shape_fn((5, 7, 3), |(y, x, c)| (y * 40 + x * 3 + c) as u8);
        let p = dir.join("a.png");
        write_png(&p, a.view()).unwrap();
        assert_eq!(read_image(&p).unwrap(), Decoded::U8(a));
        let b = Array3::from_shape_fn((4, 3, 1), |(y, x, _)| (y * 20000 + x * 7) as u16);
        let q = dir.join("b.png");
        write_png(&q, b.view()).unwrap();
        assert_eq!(read_image(&q).unwrap(), Decoded::U16(b));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn garbage_and_truncation_are_errors() {
        let p = Path::new("<memory>");
        assert!(matches!(
            decode_bytes(b"not an image", p),
            Err(Error::Decode { .. })
        ));
        let a = Array3::from_shape_fn((32, 32, 3), |(y, x, c)| (y * 8 + x + c) as u8);
        let dir = std::env::temp_dir().join(format!("chromaseg-trunc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("t.png");
        write_png(&f, a.view()).unwrap();
        let bytes = std::fs::read(&f).unwrap();
        assert!(decode_bytes(&bytes[..bytes.len() / 2], p).is_err());
        assert!(!jpeg_is_complete(&[
            0xFF, 0xD8, 0xFF, 0xDA, 0x00, 0x02, 0x12, 0x34
        ]));
        assert!(jpeg_is_complete(&[
            0xFF, 0xD8, 0xFF, 0xDA, 0x00, 0x02, 0x12, 0xFF, 0x00, 0xFF, 0xD0, 0x56, 0xFF, 0xD9, 0x00
        ]));
        assert!(!jpeg_is_complete(b"GIF89a"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn declared_size_is_checked_before_allocation() {
        let a = Array3::from_shape_fn((20, 30, 3), |(y, x, c)| (y + x + c) as u8);
        let dir = std::env::temp_dir().join(format!("chromaseg-lim-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("l.png");
        write_png(&f, a.view()).unwrap();
        let small = ReadLimits {
            max_pixels: Some(599),
            ..ReadLimits::default()
        };
        assert!(matches!(read_image_with(&f, &small), Err(Error::TooLarge { .. })));
        let exact = ReadLimits {
            max_pixels: Some(600),
            ..ReadLimits::default()
        };
        assert_eq!(read_image_with(&f, &exact).unwrap(), Decoded::U8(a));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
