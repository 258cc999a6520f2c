//! Colour kernels: purity and saturation (grey-regions paper), luminance,
//! the high-intensity mask, the HSI purity display, the 21 colorimetric
//! invariants of the sky paper and the exponential transform.
//!
//! All kernels take `(rows, cols, channels)` views of any [`Sample`] type and
//! write [`Real`](crate::Real) outputs; each has an allocating form (`purity`) and a form
//! that writes into a caller-allocated destination (`purity_into`).

mod exponential;
mod grey;
mod invariants;
mod pixelwise;
mod purity;

pub(crate) use exponential::et_map_f32;
pub use exponential::{exponential_transform, exponential_transform_into, ExpTransformParams};
pub use grey::{grey_maps, masked_histogram, GreyFeature, GreyMaps, GreyParams};
pub(crate) use invariants::affine_lut_u8;
pub use invariants::{invariant, invariant_into, ComprehensiveMethod, Invariant, InvariantParams};
pub use purity::{
    high_intensity_mask, high_intensity_mask_into, luminance, luminance_into, purity, purity_display,
    purity_display_into, purity_into, saturation, saturation_into, IntensityMeasure,
};

use crate::error::{fmt_shape, Error, Result};
use crate::parallel::position_first;
use crate::sample::Sample;
use ndarray::{ArrayView2, ArrayView3, CowArray, Ix3};

/// [`rgb_input`] for 3-channel images, for kernels outside this module.
pub(crate) fn rgb_input_pub<'a, T: Sample>(src: &'a ArrayView3<'a, T>) -> Result<CowArray<'a, T, Ix3>> {
    rgb_input(src, "image", 3)
}

/// Validate an RGB image: non-empty, `channels` channels, samples in range.
/// Returns a C-contiguous view (borrowed when the input already is).
pub(crate) fn rgb_input<'a, T: Sample>(
    src: &'a ArrayView3<'a, T>,
    what: &'static str,
    channels: usize,
) -> Result<CowArray<'a, T, Ix3>> {
    let (h, w, c) = src.dim();
    if c != channels {
        return Err(Error::Channels {
            what,
            expected: channels.to_string(),
            got: c,
        });
    }
    if h == 0 || w == 0 {
        return Err(Error::Empty {
            what,
            shape: fmt_shape(src.shape()),
        });
    }
    let cow = src.as_standard_layout();
    check_samples(cow.as_slice().expect("standard layout"), what, true)?;
    Ok(cow)
}

/// Reject non-finite samples, and (when `unit_range`) float samples outside
/// `[0, 1]`. A no-op for integer sample types.
pub(crate) fn check_samples<T: Sample>(data: &[T], what: &'static str, unit_range: bool) -> Result<()> {
    if T::INTEGER {
        return Ok(());
    }
    let bad = position_first(data, |v| if unit_range { !v.in_range() } else { !v.is_finite() });
    match bad {
        None => Ok(()),
        Some(index) => {
            let value = data[index].to_f64();
            if value.is_finite() {
                Err(Error::OutOfRange { what, value, index })
            } else {
                Err(Error::NonFinite { what, value, index })
            }
        }
    }
}

/// Check an optional valid-pixel mask against an image of `h × w` pixels and
/// return it C-contiguous. An all-False mask is an error.
pub(crate) fn mask_input<'a>(
    mask: Option<&'a ArrayView2<'a, bool>>,
    h: usize,
    w: usize,
) -> Result<Option<CowArray<'a, bool, ndarray::Ix2>>> {
    let cow = mask_shaped(mask, h, w, "the image")?;
    if let Some(c) = &cow {
        if position_first(c.as_slice().expect("standard layout"), |&v| v).is_none() {
            return Err(Error::EmptyMask);
        }
    }
    Ok(cow)
}

/// Check an optional mask's shape against `h × w` pixels of `against` and
/// return it C-contiguous (an all-False mask is allowed).
pub(crate) fn mask_shaped<'a>(
    mask: Option<&'a ArrayView2<'a, bool>>,
    h: usize,
    w: usize,
    against: &str,
) -> Result<Option<CowArray<'a, bool, ndarray::Ix2>>> {
    let Some(m) = mask else { return Ok(None) };
    if m.dim() != (h, w) {
        return Err(Error::Shape {
            what: "mask",
            expected: format!("({h}, {w}) to match {against}"),
            got: fmt_shape(m.shape()),
        });
    }
    Ok(Some(m.as_standard_layout()))
}

/// Check a destination's shape.
pub(crate) fn check_dst(what: &'static str, got: &[usize], expected: &[usize]) -> Result<()> {
    if got != expected {
        return Err(Error::Shape {
            what,
            expected: fmt_shape(expected),
            got: fmt_shape(got),
        });
    }
    Ok(())
}
