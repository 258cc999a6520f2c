//! Sample (input) and real (output) scalar types.

/// A pixel sample type accepted by the colour kernels.
///
/// Integer samples use their full range (`u8`: 0–255, `u16`: 0–65535); float
/// samples are expected in `[0, 1]`. [`Sample::to_unit`] maps a sample to
/// `[0, 1]` and [`Sample::to_8bit`] to the 8-bit scale `[0, 255]`, on which the
/// colour invariants are defined so that a `u8` image and its float
/// equivalent give identical results.
pub trait Sample: Copy + Default + Send + Sync + PartialOrd + 'static {
    /// Full-scale value as `f64` (255, 65535 or 1).
    const FULL: f64;
    /// Whether the type is an integer type (no range or finiteness checks).
    const INTEGER: bool;
    /// The raw value as `f64`.
    fn to_f64(self) -> f64;
    /// The raw value as `f32` (exact for `u8` and `u16`).
    fn to_f32(self) -> f32;
    /// The value on the unit scale `[0, 1]`.
    #[inline]
    fn to_unit(self) -> f64 {
        self.to_f64() / Self::FULL
    }
    /// The value on the 8-bit scale `[0, 255]`.
    #[inline]
    fn to_8bit(self) -> f64 {
        self.to_f64() * (255.0 / Self::FULL)
    }
    /// Whether the sample is a valid colour value (always for integers;
    /// finite and within `[0, 1]` for floats).
    fn in_range(self) -> bool;
    /// Whether the sample is finite (always for integers).
    fn is_finite(self) -> bool;
    /// Convert a unit-scale value (clamped to `[0, 1]`) back to this type,
    /// rounding half up for integers.
    fn from_unit(v: f64) -> Self;
    /// The raw integer value as an index (histogram bin); 0 for floats.
    fn index(self) -> usize;
    /// A raw value from an integer already within the type's range.
    fn from_raw(v: u32) -> Self;
}

macro_rules! impl_int_sample {
    ($t:ty, $full:expr) => {
        impl Sample for $t {
            const FULL: f64 = $full;
            const INTEGER: bool = true;
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn to_f32(self) -> f32 {
                self as f32
            }
            #[inline(always)]
            fn in_range(self) -> bool {
                true
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                true
            }
            #[inline(always)]
            fn from_unit(v: f64) -> Self {
                (v.clamp(0.0, 1.0) * $full + 0.5).floor() as $t
            }
            #[inline(always)]
            fn index(self) -> usize {
                self as usize
            }
            #[inline(always)]
            fn from_raw(v: u32) -> Self {
                v as $t
            }
        }
    };
}
impl_int_sample!(u8, 255.0);
impl_int_sample!(u16, 65535.0);

macro_rules! impl_float_sample {
    ($t:ty) => {
        impl Sample for $t {
            const FULL: f64 = 1.0;
            const INTEGER: bool = false;
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn to_f32(self) -> f32 {
                self as f32
            }
            #[inline(always)]
            fn in_range(self) -> bool {
                (0.0..=1.0).contains(&self)
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline(always)]
            fn from_unit(v: f64) -> Self {
                v.clamp(0.0, 1.0) as $t
            }
            #[inline(always)]
            fn index(self) -> usize {
                0
            }
            #[inline(always)]
            fn from_raw(v: u32) -> Self {
                v as $t
            }
        }
    };
}
impl_float_sample!(f32);
impl_float_sample!(f64);

/// A floating-point output type (`f32` or `f64`).
///
/// Per-pixel kernels compute in their output precision, so that `f32`
/// kernels vectorise with twice the lanes; the arithmetic operators are part
/// of the bound for that reason.
pub trait Real:
    Copy
    + Send
    + Sync
    + Default
    + PartialOrd
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + 'static
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// The smallest positive normal value.
    const MIN_POSITIVE: Self;
    /// Convert from `f64` (rounding to nearest for `f32`).
    fn from_f64(v: f64) -> Self;
    /// Convert to `f64`.
    fn to_f64(self) -> f64;
    /// Convert a raw sample value (exact for 8- and 16-bit integers).
    fn from_sample<T: Sample>(v: T) -> Self;
    /// The larger of two values.
    #[inline(always)]
    fn max_of(self, other: Self) -> Self {
        if other > self {
            other
        } else {
            self
        }
    }
    /// The smaller of two values.
    #[inline(always)]
    fn min_of(self, other: Self) -> Self {
        if other < self {
            other
        } else {
            self
        }
    }
    /// Absolute value.
    fn abs(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Exponential. `f64` uses the C library; `f32` a branch-free
    /// range reduction and degree-6 polynomial (within 2 ulp for
    /// |x| ≤ 87) so that it vectorises.
    fn exp(self) -> Self;
    /// Four-quadrant arctangent of `self / x` in `(−π, π]`, with
    /// `atan2(0, 0) = 0` and `atan2(±0, x < 0) = π` (no negative zero).
    /// `f64` uses the C library; `f32` uses a branch-free minimax polynomial
    /// (max error 7e-8 rad before the quadrant fix-up, within about one f32
    /// ulp of the result, ≤ 3.1e-7 rad near ±π) so that it vectorises.
    fn atan2(self, x: Self) -> Self;
}

/// Minimax coefficients of atan(t) / t as a polynomial in t² on [0, 1]
/// (fitted for f32 evaluation; max error 7e-8 rad).
const ATAN_F32: [f32; 8] = [
    0.999_999_34,
    -0.333_298_62,
    0.199_465_68,
    -0.139_086_37,
    0.096_422_14,
    -0.055_912_56,
    0.021_863_12,
    -0.004_054_612,
];

/// e^x for f32: x = n ln 2 + r with |r| ≤ ln 2 / 2, e^r by its Taylor
/// polynomial to degree 6 (truncation below 2⁻²⁴ relative), times 2^n built
/// from the exponent bits. Inputs are clamped to [−87, 88].
#[inline(always)]
fn exp_f32(x: f32) -> f32 {
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // Round to nearest without a libm call: add and subtract 1.5 * 2^23.
    const MAGIC: f32 = 12_582_912.0;
    let x = x.clamp(-87.0, 88.0);
    let n = (x * std::f32::consts::LOG2_E + MAGIC) - MAGIC;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.0
        + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    let scale = f32::from_bits(((n as i32 + 127) as u32) << 23);
    p * scale
}

#[inline(always)]
fn atan2_f32(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let mx = if ay > ax { ay } else { ax };
    let mn = if ay > ax { ax } else { ay };
    let t = mn
        / if mx > f32::MIN_POSITIVE {
            mx
        } else {
            f32::MIN_POSITIVE
        };
    let s = t * t;
    let mut p = ATAN_F32[7];
    for k in (0..7).rev() {
        p = p * s + ATAN_F32[k];
    }
    let mut a = t * p;
    if ay > ax {
        a = std::f32::consts::FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = std::f32::consts::PI - a;
    }
    if y < 0.0 {
        a = -a;
    }
    a
}
impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const MIN_POSITIVE: Self = f32::MIN_POSITIVE;
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn from_sample<T: Sample>(v: T) -> Self {
        v.to_f32()
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f32::abs(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        f32::ln(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        atan2_f32(self, x)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        exp_f32(self)
    }
}
impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const MIN_POSITIVE: Self = f64::MIN_POSITIVE;
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn from_sample<T: Sample>(v: T) -> Self {
        v.to_f64()
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        f64::ln(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        (self + 0.0).atan2(x + 0.0)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        f64::exp(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_exp_matches_libm() {
        let mut worst = 0.0f64;
        for i in -8700..=8800 {
            let x = i as f32 * 0.01;
            let got = Real::exp(x) as f64;
            let want = (x as f64).exp();
            worst = worst.max((got - want).abs() / want);
        }
        assert!(worst < 2.5e-7, "worst relative error {worst}");
        assert_eq!(Real::exp(0.0f32), 1.0);
    }

    #[test]
    fn fast_atan2_matches_libm() {
        let mut worst = 0.0f64;
        let n = 400;
        for i in 0..=n {
            for j in 0..=n {
                let y = (i as f32 - n as f32 / 2.0) * 0.37;
                let x = (j as f32 - n as f32 / 2.0) * 0.53;
                let got = Real::atan2(y, x) as f64;
                let want = ((y as f64) + 0.0).atan2((x as f64) + 0.0);
                worst = worst.max((got - want).abs());
            }
        }
        // The polynomial is good to 7e-8 rad; near ±π one f32 ulp is 2.4e-7.
        assert!(worst < 4e-7, "worst error {worst}");
        assert_eq!(Real::atan2(0.0f32, 0.0), 0.0);
        assert_eq!(Real::atan2(0.0f32, -1.0), std::f32::consts::PI);
        assert_eq!(Real::atan2(1.0f32, 0.0), std::f32::consts::FRAC_PI_2);
    }
}
