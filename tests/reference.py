"""Slow, independent numpy transcriptions of chromaseg's colour kernels.

Every function here is written straight from the contract (/work/notes/api.md) and the
algorithm sheet (../shared/specs/algorithms.md, sections B and C).  They favour being
obviously correct over being fast: loops are written out where the definition is a loop,
and nothing here imports chromaseg.

Conventions
-----------
* Images are passed channels-last, shape (M, N, 3), in any of the accepted dtypes.
* "unit scale"  : values in [0, 1]   (uint8 / 255, uint16 / 65535, floats as they are).
* "8-bit scale" : values in [0, 255] (uint8 as is, uint16 * 255 / 65535, floats * 255).
  All invariants are defined on the 8-bit scale (api.md).
* All arithmetic is float64.

The module also holds the small helpers shared by the two test files (image factories,
tolerances, comparisons), because the test suite has no conftest.py of its own.
"""

from __future__ import annotations

import colorsys
import math

import numpy as np

# --------------------------------------------------------------------------------------
# Scales
# --------------------------------------------------------------------------------------

INVARIANT_NAMES = (
    "affine", "greyworld", "rgb_rank", "ccci", "maxrgb", "chromaticity", "comprehensive",
    "c1c2c3", "m1m2m3", "l1l2l3", "l4l5l6", "c4c5c6", "crcgcb", "m4m5m6", "a1a2a3", "l2",
    "mintensity", "hsl", "crcb", "o1o2", "redcoord",
)
INVARIANT_CHANNELS = {name: (2 if name in ("crcb", "o1o2") else 3) for name in INVARIANT_NAMES}

# invariants with a per-image statistic (pixels outside a mask must not influence them)
PER_IMAGE_INVARIANTS = ("affine", "greyworld", "rgb_rank", "maxrgb", "comprehensive",
                        "c4c5c6", "a1a2a3", "redcoord")
# invariants whose output at a pixel depends only on that pixel
PER_PIXEL_INVARIANTS = ("chromaticity", "c1c2c3", "l1l2l3", "l4l5l6", "crcgcb", "l2",
                        "mintensity", "hsl", "crcb", "o1o2")
NEIGHBOURHOOD_INVARIANTS = ("ccci", "m1m2m3", "m4m5m6")
# invariants whose output is an angle in radians (compare circularly, period 2 pi)
ANGLE_INVARIANTS = ("a1a2a3",)


def full_scale(dtype) -> float:
    dtype = np.dtype(dtype)
    if dtype == np.uint8:
        return 255.0
    if dtype == np.uint16:
        return 65535.0
    if dtype.kind == "f":
        return 1.0
    raise TypeError(f"not an accepted colour dtype: {dtype}")


def unit_scale(image) -> np.ndarray:
    image = np.asarray(image)
    return image.astype(np.float64) / full_scale(image.dtype)


def eight_bit_scale(image) -> np.ndarray:
    image = np.asarray(image)
    x = image.astype(np.float64)
    if image.dtype == np.uint8:
        return x
    if image.dtype == np.uint16:
        return x * 255.0 / 65535.0
    return x * 255.0


def expected_float_dtype(dtype):
    """Output float dtype of the colour kernels for an input dtype (api.md dtype policy)."""
    return np.float64 if np.dtype(dtype) == np.float64 else np.float32


# --------------------------------------------------------------------------------------
# chromaseg.color
# --------------------------------------------------------------------------------------

def purity(image) -> np.ndarray:
    """S' = 1 - min/max, computed from the raw channel values (the numpy min/max form)."""
    image = np.asarray(image)
    mn = image.min(axis=-1).astype(np.float64)
    mx = image.max(axis=-1).astype(np.float64)
    out = np.zeros(mx.shape)
    nz = mx != 0
    out[nz] = 1.0 - mn[nz] / mx[nz]
    return out


def saturation(image) -> np.ndarray:
    """S = 1 - 3 min / (R + G + B); sum 0 -> 0."""
    x = np.asarray(image).astype(np.float64)
    s = x[..., 0] + x[..., 1] + x[..., 2]
    mn = x.min(axis=-1)
    out = np.zeros(s.shape)
    nz = s != 0
    out[nz] = 1.0 - 3.0 * mn[nz] / s[nz]
    return out


def luminance(image) -> np.ndarray:
    """BT.601 luma on the unit scale."""
    image = np.asarray(image)
    x = image.astype(np.float64)
    return (0.299 * x[..., 0] + 0.587 * x[..., 1] + 0.114 * x[..., 2]) / full_scale(image.dtype)


def intensity_measure(image, measure: str) -> np.ndarray:
    """The high-intensity measure in the image's own units (not normalised)."""
    x = np.asarray(image).astype(np.float64)
    if measure == "intensity":
        return (x[..., 0] + x[..., 1] + x[..., 2]) / 3.0
    if measure == "max":
        return x.max(axis=-1)
    if measure == "luminance":
        return 0.299 * x[..., 0] + 0.587 * x[..., 1] + 0.114 * x[..., 2]
    raise ValueError(measure)


def high_intensity_mask(image, threshold=0.9, measure="intensity"):
    """Returns (mask, ambiguous): mask = measure > threshold * full_scale (strict);
    `ambiguous` marks pixels within rounding distance of the threshold, where a float32
    implementation may legitimately decide either way."""
    image = np.asarray(image)
    m = intensity_measure(image, measure)
    t = threshold * full_scale(image.dtype)
    ambiguous = np.abs(m - t) <= 1e-6 * full_scale(image.dtype)
    return m > t, ambiguous


# ---- Gonzalez & Woods RGB <-> HSI, written as in the textbook (angles in degrees) ----

def rgb_to_hsi_gw(rgb):
    """Gonzalez & Woods (Digital Image Processing, section 6.2.3), unit-scale RGB.

    theta = arccos( 0.5 [(R-G)+(R-B)] / sqrt((R-G)^2 + (R-B)(G-B)) )
    H = theta if B <= G else 360 - theta;  S = 1 - 3 min(R,G,B)/(R+G+B);  I = (R+G+B)/3.
    H is undefined (set to 0 here) for grey pixels; S is undefined (0 here) for black.
    """
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    num = 0.5 * ((r - g) + (r - b))
    den = np.sqrt((r - g) ** 2 + (r - b) * (g - b))
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(den > 0, num / np.where(den > 0, den, 1.0), 1.0)
    theta = np.degrees(np.arccos(np.clip(ratio, -1.0, 1.0)))
    h = np.where(b <= g, theta, 360.0 - theta)
    total = r + g + b
    i = total / 3.0
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(total > 0, 1.0 - 3.0 * np.minimum(np.minimum(r, g), b)
                     / np.where(total > 0, total, 1.0), 0.0)
    return h, s, i


def hsi_to_rgb_gw(h, s, i):
    """Gonzalez & Woods inverse with the three sector formulas (H in degrees)."""
    h = np.asarray(h, dtype=np.float64)
    r = np.empty_like(h)
    g = np.empty_like(h)
    b = np.empty_like(h)
    cosd = lambda a: np.cos(np.radians(a))  # noqa: E731

    rg = (h >= 0) & (h < 120)           # RG sector
    hh = h[rg]
    b[rg] = i[rg] * (1 - s[rg])
    r[rg] = i[rg] * (1 + s[rg] * cosd(hh) / cosd(60 - hh))
    g[rg] = 3 * i[rg] - (r[rg] + b[rg])

    gb = (h >= 120) & (h < 240)         # GB sector
    hh = h[gb] - 120
    r[gb] = i[gb] * (1 - s[gb])
    g[gb] = i[gb] * (1 + s[gb] * cosd(hh) / cosd(60 - hh))
    b[gb] = 3 * i[gb] - (r[gb] + g[gb])

    br = (h >= 240) & (h <= 360)        # BR sector
    hh = h[br] - 240
    g[br] = i[br] * (1 - s[br])
    b[br] = i[br] * (1 + s[br] * cosd(hh) / cosd(60 - hh))
    r[br] = 3 * i[br] - (g[br] + b[br])
    return np.stack([r, g, b], axis=-1)


def purity_display_unit(image) -> np.ndarray:
    """Literal HSI round trip with S replaced by S', clipped to [0, 1]; unit scale, float64.
    Grey (S = 0, includes black) pixels are returned unchanged."""
    u = unit_scale(image)
    h, s, i = rgb_to_hsi_gw(u)
    s_prime = purity(u)
    out = np.clip(hsi_to_rgb_gw(h, s_prime, i), 0.0, 1.0)
    grey = s == 0
    out[grey] = u[grey]
    return out


def purity_display(image) -> np.ndarray:
    """purity_display in the input's dtype (integers: round half up)."""
    image = np.asarray(image)
    v = purity_display_unit(image)
    if image.dtype.kind == "u":
        full = full_scale(image.dtype)
        return np.floor(v * full + 0.5).astype(image.dtype)
    return v.astype(image.dtype)


def purity_display_exact_integer(image) -> np.ndarray:
    """Exact rational purity_display for integer images (used only to decide exact ties
    of the round-half-up rule).  Uses the affine form C' = I + (S'/S)(C - I), which the
    literal round trip above reproduces to ~1e-12; every step here is a Fraction."""
    from fractions import Fraction
    image = np.asarray(image)
    full = int(full_scale(image.dtype))
    out = np.empty_like(image)
    for idx in np.ndindex(*image.shape[:-1]):
        p = [int(v) for v in image[idx]]
        total, mn, mx = sum(p), min(p), max(p)
        if mn == mx:
            out[idx] = p
            continue
        i = Fraction(total, 3)
        ratio = (1 - Fraction(mn, mx)) / (1 - Fraction(3 * mn, total))
        for c in range(3):
            v = min(max(i + ratio * (p[c] - i), Fraction(0)), Fraction(full))
            out[idx + (c,)] = math.floor(v + Fraction(1, 2))
    return out


# --------------------------------------------------------------------------------------
# The 21 invariants.  X is (M, N, 3) float64 on the 8-bit scale, mask (M, N) bool.
# --------------------------------------------------------------------------------------

def _mask(X, mask):
    if mask is None:
        return np.ones(X.shape[:2], dtype=bool)
    return np.asarray(mask, dtype=bool)


def _safe_div(num, den, fallback):
    num, den = np.broadcast_arrays(np.asarray(num, float), np.asarray(den, float))
    out = np.full(num.shape, float(fallback))
    nz = den != 0
    out[nz] = num[nz] / den[nz]
    return out


def _edge_pad(P):
    return np.pad(P, ((1, 1), (1, 1), (0, 0)), mode="edge")


def inv_affine_global(X, mask=None):
    valid = _mask(X, mask)
    out = np.zeros_like(X)
    for c in range(3):
        vals = X[valid, c]
        if vals.max() == vals.min():     # a constant channel has std 0 exactly
            continue
        mu = vals.mean()
        sd = math.sqrt(((vals - mu) ** 2).mean())   # population std
        out[..., c] = (X[..., c] - mu) / sd
    return out


def inv_affine_local(X, window, mask=None):
    """Returns (out, empty): `empty` marks pixels whose window holds no mask pixel
    (unspecified by the contract; 0 here)."""
    valid = _mask(X, mask)
    M, N, _ = X.shape
    r = window // 2
    out = np.zeros_like(X)
    empty = np.zeros((M, N), dtype=bool)
    for y in range(M):
        for x in range(N):
            y0, y1 = max(0, y - r), min(M, y + r + 1)
            x0, x1 = max(0, x - r), min(N, x + r + 1)
            win = X[y0:y1, x0:x1][valid[y0:y1, x0:x1]]
            if win.shape[0] == 0:
                empty[y, x] = True
                continue
            for c in range(3):
                vals = win[:, c]
                mu = vals.mean()
                var = ((vals - mu) ** 2).mean()
                if var <= 1e-9:
                    continue
                out[y, x, c] = (X[y, x, c] - mu) / math.sqrt(var)
    return out, empty


def window_variance(X, window, mask=None):
    """Per-pixel, per-channel masked window variance (8-bit scale), as in inv_affine_local."""
    valid = _mask(X, mask)
    M, N, _ = X.shape
    r = window // 2
    var = np.zeros_like(X)
    for y in range(M):
        for x in range(N):
            win = X[max(0, y - r):y + r + 1, max(0, x - r):x + r + 1][
                valid[max(0, y - r):y + r + 1, max(0, x - r):x + r + 1]]
            if win.shape[0]:
                var[y, x] = win.var(axis=0)
    return var


def inv_greyworld(X, mask=None):
    valid = _mask(X, mask)
    out = np.zeros_like(X)
    for c in range(3):
        mu = X[valid, c].mean()
        if mu != 0:
            out[..., c] = X[..., c] / mu
    return out


def inv_rgb_rank(X, mask=None):
    """#{valid q : C(q) <= C(p)} / N_valid, by brute-force counting."""
    valid = _mask(X, mask)
    n_valid = int(valid.sum())
    out = np.zeros_like(X)
    for c in range(3):
        vals = X[valid, c]
        flat = X[..., c].ravel()
        counts = np.empty(flat.shape[0])
        for start in range(0, flat.shape[0], 256):
            chunk = flat[start:start + 256]
            counts[start:start + 256] = (vals[None, :] <= chunk[:, None]).sum(axis=1)
        out[..., c] = (counts / n_valid).reshape(X.shape[:2])
    return out


def inv_ccci(X, offset=1.0):
    L = np.log(X + offset)
    P = _edge_pad(L)
    return P[:-2, 1:-1] + P[2:, 1:-1] + P[1:-1, :-2] + P[1:-1, 2:] - 4.0 * P[1:-1, 1:-1]


def inv_maxrgb(X, mask=None):
    valid = _mask(X, mask)
    out = np.zeros_like(X)
    for c in range(3):
        mx = X[valid, c].max()
        if mx != 0:
            out[..., c] = X[..., c] / mx
    return out


def inv_chromaticity(X):
    s = X.sum(axis=-1, keepdims=True)
    return _safe_div(X, s, 1.0 / 3.0)


def inv_comprehensive(X, mask=None, tolerance=1e-7, max_iter=50):
    """Finlayson, Schiele & Crowley 1998, the iterative form, written as the loop it is."""
    valid = _mask(X, mask)
    n = float(valid.sum())
    M, N, _ = X.shape
    x = X.copy()
    for _ in range(max_iter):
        old = x.copy()
        new = np.empty_like(x)
        # (i) per pixel: divide by the pixel's channel sum (black -> 1/3 each)
        for yy in range(M):
            for xx in range(N):
                s = x[yy, xx, 0] + x[yy, xx, 1] + x[yy, xx, 2]
                if s == 0:
                    new[yy, xx, :] = 1.0 / 3.0
                else:
                    new[yy, xx, :] = x[yy, xx, :] / s
        # (ii) per channel: scale so that the valid pixels' channel sum is N/3
        for c in range(3):
            total = math.fsum(new[valid, c])
            if total == 0:
                new[..., c] = 0.0
            else:
                new[..., c] = new[..., c] * (n / 3.0) / total
        x = new
        if np.max(np.abs(x - old)) < tolerance:
            break
    return x


def inv_comprehensive_log(X, mask=None):
    """Kovesi's logcolournormalization (Finlayson & Xu 2002), as specified in api.md."""
    valid = _mask(X, mask)
    u = X / 255.0
    l = np.log(u + 0.01)
    l = l - l.mean(axis=-1, keepdims=True)
    for c in range(3):
        l[..., c] = l[..., c] - l[valid, c].mean()
    return np.clip((np.exp(l) - 0.01) / 3.0, 0.0, 1.0)


def inv_c1c2c3(X):
    R, G, B = X[..., 0], X[..., 1], X[..., 2]
    # numpy's arctan2(0, 0) is 0, as the contract requires
    return np.stack([np.arctan2(R, np.maximum(G, B)),
                     np.arctan2(G, np.maximum(R, B)),
                     np.arctan2(B, np.maximum(R, G))], axis=-1)


def _log_ratio_planes(X, offset):
    lr = np.log(X[..., 0] + offset)
    lg = np.log(X[..., 1] + offset)
    lb = np.log(X[..., 2] + offset)
    return np.stack([lr - lg, lr - lb, lg - lb], axis=-1)


def _central_differences(P):
    Q = _edge_pad(P)
    dx = (Q[1:-1, 2:] - Q[1:-1, :-2]) / 2.0
    dy = (Q[2:, 1:-1] - Q[:-2, 1:-1]) / 2.0
    return dx, dy


def inv_m1m2m3(X, offset=1.0):
    dx, dy = _central_differences(_log_ratio_planes(X, offset))
    return np.sqrt(dx ** 2 + dy ** 2)


def inv_m4m5m6(X, offset=1.0):
    dx, _ = _central_differences(_log_ratio_planes(X, offset))
    return dx


def inv_l1l2l3(X):
    R, G, B = X[..., 0], X[..., 1], X[..., 2]
    d = np.stack([(R - G) ** 2, (R - B) ** 2, (G - B) ** 2], axis=-1)
    return _safe_div(d, d.sum(axis=-1, keepdims=True), 1.0 / 3.0)


def inv_l4l5l6(X):
    R, G, B = X[..., 0], X[..., 1], X[..., 2]
    d = np.stack([np.abs(R - G), np.abs(R - B), np.abs(G - B)], axis=-1)
    return _safe_div(d, d.sum(axis=-1, keepdims=True), 1.0 / 3.0)


def inv_c4c5c6(X, mask=None):
    return inv_c1c2c3(inv_greyworld(X, mask))


def inv_crcgcb(X):
    Y = 0.299 * X[..., 0] + 0.587 * X[..., 1] + 0.114 * X[..., 2]
    return X - Y[..., None]


def _atan2_half_open(y, x):
    """atan2 with range (-pi, pi] and atan2(0, 0) = 0."""
    a = np.arctan2(y, x)
    a = np.where(a == -np.pi, np.pi, a)
    return np.where((y == 0) & (x == 0), 0.0, a)


def inv_a1a2a3(X, mask=None, window=None):
    if window is None:
        A = inv_affine_global(X, mask)
    else:
        A, _ = inv_affine_local(X, window, mask)
    R, G, B = A[..., 0], A[..., 1], A[..., 2]
    return np.stack([_atan2_half_open(G, R), _atan2_half_open(B, G), _atan2_half_open(R, B)],
                    axis=-1)


def a1a2a3_conditioning(X, mask=None, window=None):
    """For each output channel, the norm of its atan2 argument pair.  Where it is tiny the
    angle is ill-conditioned (both arguments are rounding noise around 0)."""
    if window is None:
        A = inv_affine_global(X, mask)
    else:
        A, _ = inv_affine_local(X, window, mask)
    R, G, B = A[..., 0], A[..., 1], A[..., 2]
    return np.stack([np.hypot(G, R), np.hypot(B, G), np.hypot(R, B)], axis=-1)


def inv_l2(X):
    n = np.sqrt((X ** 2).sum(axis=-1, keepdims=True))
    return _safe_div(X, n, 1.0 / math.sqrt(3.0))


def inv_mintensity(X):
    return _safe_div(X, X.max(axis=-1, keepdims=True), 0.0)


def inv_hsl(X):
    """(H, S, L) from colorsys.rgb_to_hls (which returns h, l, s) on unit-scale values."""
    U = X / 255.0
    out = np.empty_like(U)
    for idx in np.ndindex(*U.shape[:2]):
        h, l, s = colorsys.rgb_to_hls(*(float(v) for v in U[idx]))
        out[idx] = (h, s, l)
    return out


def inv_crcb(X):
    R, G, B = X[..., 0], X[..., 1], X[..., 2]
    cr = 128.0 + 0.5 * R - 0.418688 * G - 0.081312 * B
    cb = 128.0 - 0.168736 * R - 0.331264 * G + 0.5 * B
    return np.stack([cr, cb], axis=-1)


def inv_o1o2(X):
    R, G, B = X[..., 0], X[..., 1], X[..., 2]
    return np.stack([(R - G) / math.sqrt(2.0), (R + G - 2.0 * B) / math.sqrt(6.0)], axis=-1)


def inv_redcoord(X, mask=None):
    return inv_affine_global(X, mask)


def invariant(image, name, mask=None, *, window=None, offset=1.0, tolerance=1e-7,
              max_iter=50, method="iterative"):
    """Reference for chromaseg.color.invariant, channels-last in and out, float64."""
    X = eight_bit_scale(image)
    if name == "affine":
        return inv_affine_global(X, mask) if window is None else inv_affine_local(X, window, mask)[0]
    if name == "greyworld":
        return inv_greyworld(X, mask)
    if name == "rgb_rank":
        return inv_rgb_rank(X, mask)
    if name == "ccci":
        return inv_ccci(X, offset)
    if name == "maxrgb":
        return inv_maxrgb(X, mask)
    if name == "chromaticity":
        return inv_chromaticity(X)
    if name == "comprehensive":
        if method == "log":
            return inv_comprehensive_log(X, mask)
        return inv_comprehensive(X, mask, tolerance, max_iter)
    if name == "c1c2c3":
        return inv_c1c2c3(X)
    if name == "m1m2m3":
        return inv_m1m2m3(X, offset)
    if name == "l1l2l3":
        return inv_l1l2l3(X)
    if name == "l4l5l6":
        return inv_l4l5l6(X)
    if name == "c4c5c6":
        return inv_c4c5c6(X, mask)
    if name == "crcgcb":
        return inv_crcgcb(X)
    if name == "m4m5m6":
        return inv_m4m5m6(X, offset)
    if name == "a1a2a3":
        return inv_a1a2a3(X, mask, window)
    if name == "l2":
        return inv_l2(X)
    if name == "mintensity":
        return inv_mintensity(X)
    if name == "hsl":
        return inv_hsl(X)
    if name == "crcb":
        return inv_crcb(X)
    if name == "o1o2":
        return inv_o1o2(X)
    if name == "redcoord":
        return inv_redcoord(X, mask)
    raise ValueError(name)


# --------------------------------------------------------------------------------------
# Exponential transform (sheet section C)
# --------------------------------------------------------------------------------------

def exponential_transform(image, out_range=(0.0, 255.0), mask=None, percentiles=None):
    """Channels-last (M, N, C) or (M, N); float64 result."""
    I = np.asarray(image).astype(np.float64)
    squeeze = I.ndim == 2
    if squeeze:
        I = I[..., None]
    valid = np.ones(I.shape[:2], dtype=bool) if mask is None else np.asarray(mask, bool)
    omin, omax = float(out_range[0]), float(out_range[1])
    out = np.empty_like(I)
    for c in range(I.shape[-1]):
        vals = I[valid, c]
        if percentiles is None:
            imin, imax = vals.min(), vals.max()
        else:
            imin, imax = np.percentile(vals, percentiles, method="linear")
        if imax == imin:
            out[..., c] = omin
            continue
        chi = np.clip(I[..., c], imin, imax) - imin
        xi = (imax - imin) / math.log(omax - omin + 1.0)
        out[..., c] = np.clip(np.exp(chi / xi) - 1.0 + omin, omin, omax)
    return out[..., 0] if squeeze else out


# --------------------------------------------------------------------------------------
# Test helpers (shared by test_color.py and test_invariants.py)
# --------------------------------------------------------------------------------------

COLOUR_DTYPES = (np.uint8, np.uint16, np.float32, np.float64)
ACCEPTED_DTYPES = (np.uint8, np.uint16, np.float16, np.float32, np.float64)
REJECTED_DTYPES = (np.bool_, np.int8, np.int16, np.int32, np.int64, np.uint32, np.uint64,
                   np.complex64, np.complex128, np.object_)


def random_image(shape, dtype, seed):
    rng = np.random.default_rng(seed)
    dtype = np.dtype(dtype)
    if dtype == np.uint8:
        return rng.integers(0, 256, size=shape, dtype=np.uint8)
    if dtype == np.uint16:
        return rng.integers(0, 65536, size=shape, dtype=np.uint16)
    return rng.random(shape).astype(dtype)


def from_unit(u, dtype):
    """Unit-scale float64 values -> an image of `dtype` (integers rounded)."""
    u = np.asarray(u, dtype=np.float64)
    dtype = np.dtype(dtype)
    if dtype.kind == "u":
        return np.round(u * full_scale(dtype)).astype(dtype)
    return u.astype(dtype)


PRIMARIES = {
    "red": (1, 0, 0), "green": (0, 1, 0), "blue": (0, 0, 1),
    "cyan": (0, 1, 1), "magenta": (1, 0, 1), "yellow": (1, 1, 0),
}


def degenerate_images_unit():
    """name -> unit-scale float64 (M, N, 3) image."""
    rng = np.random.default_rng(1234)
    imgs = {
        "black": np.zeros((5, 4, 3)),
        "white": np.ones((5, 4, 3)),
        "grey_half": np.full((4, 6, 3), 0.5),
        "grey_awkward": np.full((6, 5, 3), 0.3),
        "grey_ramp": np.repeat(np.linspace(0, 1, 20).reshape(4, 5, 1), 3, axis=2),
        "primaries_2x3": np.array(list(PRIMARIES.values()), dtype=float).reshape(2, 3, 3),
        "one_by_one": rng.random((1, 1, 3)),
        "one_row": rng.random((1, 9, 3)),
        "one_column": rng.random((9, 1, 3)),
        "odd_7x5": rng.random((7, 5, 3)),
    }
    for name, rgb in PRIMARIES.items():
        imgs["flat_" + name] = np.broadcast_to(np.array(rgb, float), (3, 4, 3)).copy()
    # random image with black, white and grey pixels sprinkled in
    mixed = rng.random((8, 7, 3))
    mixed[0, 0] = 0.0
    mixed[3, 2] = 1.0
    mixed[5, 5] = 0.5
    mixed[7, 1] = (1.0, 0.0, 0.0)
    mixed[2, 6] = (0.0, 1.0, 1.0)
    imgs["mixed"] = mixed
    return imgs


def float_tolerance(out_dtype, scale=1.0, loose=False):
    """(rtol, atol) for comparing an implementation output against a float64 reference."""
    scale = max(1.0, float(scale))
    if np.dtype(out_dtype) == np.float64:
        t = 1e-6 if loose else 1e-10
    else:
        t = 1e-4 if loose else 1e-5
    return t, t * scale


def circular_distance(a, b, period):
    d = np.abs(np.asarray(a, float) - np.asarray(b, float)) % period
    return np.minimum(d, period - d)
