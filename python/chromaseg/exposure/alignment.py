"""Radiometric alignment (intensity mapping functions, roll-off) and geometric alignment (phase correlation, warping) of the secondary exposure."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _core
from .._validate import as_array, choice_param, float_param
from ..errors import InvalidInputError
from ._frames import _as_u8, _frame, _luma
from .control import EV_LIMIT
from .params import Radiometric




def _rolloff(g: np.ndarray, knee: float, white: float) -> tuple[np.ndarray, bool, bool]:
    """Bring a mapping that leaves the 8-bit range back into it smoothly
    (8-bit scale, one row per channel).

    A row whose values exceed 255 is rolled off above ``knee`` towards
    ``white`` (y = knee + s·(1 − e^{−(g − knee)/s}), s = white − knee: slope 1
    at the knee); a row that darkens (its mean gain below 0.95) gets the
    mirrored toe below 255 − knee towards 255 − white, so that shadows it
    maps under the primary's black stay distinguishable. Rows that stay in
    range and do not darken (an identity mapping, for one) are unchanged.
    Also returns whether any row was rolled off at the top and at the
    bottom.
    """
    out = g.astype(np.float64).copy()
    span = white - knee
    lv = np.arange(1, 256, dtype=np.float64)
    exceeds = darkens = False
    for c in range(out.shape[0]):
        row = out[c]
        if row.max() > 255.5:
            exceeds = True
            hi = row > knee
            row[hi] = knee + span * -np.expm1(-(row[hi] - knee) / span)
        if np.mean(row[1:] / lv) < 0.95:
            darkens = True
            toe = 255.0 - knee
            lo = row < toe
            row[lo] = toe - span * -np.expm1(-(toe - row[lo]) / span)
    return out, exceeds, darkens


def _soft_clip(x: np.ndarray, knee: float, white: float, *, highlights: bool) -> np.ndarray:
    """The highlight roll-off of :func:`_rolloff` (``highlights``) or its
    mirrored toe on every value of an 8-bit-scale float image (float32)."""
    span = white - knee
    y = x.astype(np.float32, copy=True)
    if highlights:
        hi = y > knee
        y[hi] = knee + span * -np.expm1(-(y[hi] - knee) / span)
    else:
        toe = 255.0 - knee
        lo = y < toe
        y[lo] = toe - span * -np.expm1(-(toe - y[lo]) / span)
    return y


def _imf_histogram(hs: np.ndarray, hp: np.ndarray, clip_lo: int = 2, clip_hi: int = 253, minq: float = 0.002) -> np.ndarray | None:
    """One channel's mapping from the two 256-bin histograms (histogram
    specification), extrapolated by proportion beyond the primary's clipped
    ends; None when they overlap too little."""
    lv = np.arange(256, dtype=np.float64)
    ns, np_ = hs.sum(), hp.sum()
    if ns == 0 or np_ == 0:
        return None
    fs = np.cumsum(hs) / ns
    fp = np.cumsum(hp) / np_
    qs = fs - hs / ns / 2.0
    qp = fp - hp / np_ / 2.0
    keep = hp > 0
    g = np.interp(qs, qp[keep], lv[keep])
    qlo, qhi = fp[clip_lo], fp[clip_hi - 1]
    ok = (qs > qlo + minq) & (qs < qhi - minq) & (hs > 0)
    idx = np.nonzero(ok)[0]
    if idx.size < 2:
        return None
    i0, i1 = idx[0], idx[-1]
    g = np.interp(lv, lv[idx], g[idx])
    hi = lv > i1
    g[hi] = g[i1] * (lv[hi] + 0.5) / (i1 + 0.5)
    lo = lv < i0
    g[lo] = g[i0] * (lv[lo] + 0.5) / (i0 + 0.5)
    return np.maximum.accumulate(g)


def _imf_joint(s: np.ndarray, pr: np.ndarray, valid: np.ndarray, min_count: int = 5) -> np.ndarray | None:
    """One channel's mapping from corresponding pixels valid in both: the
    mean primary level of each secondary level, monotone, extrapolated by
    proportion."""
    lv = np.arange(256, dtype=np.float64)
    ss, pp = s[valid], pr[valid].astype(np.float64)
    cnt = np.bincount(ss, minlength=256).astype(np.float64)
    tot = np.bincount(ss, weights=pp, minlength=256)
    ok = cnt >= min_count
    idx = np.nonzero(ok)[0]
    if idx.size < 2:
        return None
    g = np.interp(lv, lv[idx], tot[idx] / cnt[idx])
    i0, i1 = idx[0], idx[-1]
    hi = lv > i1
    g[hi] = g[i1] * (lv[hi] + 0.5) / (i1 + 0.5)
    lo = lv < i0
    g[lo] = g[i0] * (lv[lo] + 0.5) / (i0 + 0.5)
    return np.maximum.accumulate(g)


def intensity_mapping(
    secondary: Any,
    primary: Any,
    *,
    method: Radiometric = "histogram",
    valid: Any = None,
    exposure_values: tuple[float, float] | None = None,
    gamma: float = 2.2,
    knee: float | None = 190.0 / 255.0,
    white: float = 240.0 / 255.0,
) -> tuple[np.ndarray, float]:
    """Radiometric alignment: a table mapping the secondary frame's 8-bit
    levels onto the primary's, per channel.

    Parameters
    ----------
    secondary, primary : (M, N) or (M, N, 3) array_like
        The two frames, same shape and dtype (non-uint8 frames are
        quantised to 8 bits for the estimate).
    method : {"histogram", "joint", "ratio", "exposure", "none"}, keyword-only
        "histogram": histogram specification g = F_p⁻¹ ∘ F_s (the intensity
        mapping function of a static scene can be read from the two
        histograms alone, Grossberg and Nayar 2003), trusted where the
        primary is not clipped (levels 2–252) and extrapolated by proportion
        beyond; "joint": the mean primary level of each secondary level over
        corresponding pixels valid in both (levels 8–247 in both; needs the
        frames registered); "ratio": the single gain per channel that best
        matches the histogram mapping (median of g(s)/s over the trusted
        levels, count-weighted); "exposure": the gain
        2^((EV_s − EV_p)/γ)... see ``exposure_values``; "none": identity.
    valid : (M, N) bool array_like, optional, keyword-only
        Pixels to use ("joint" and "histogram"; e.g. the overlap of two
        registered cameras).
    exposure_values : (float, float), keyword-only
        (EV_primary, EV_secondary) for "exposure": the secondary received
        2^(EV_s − EV_p) times less light, so its samples are multiplied by
        2^((EV_s − EV_p)/γ) (a pure-gamma camera response).
    gamma : float, keyword-only
    knee, white : float or None, keyword-only
        Roll-off of the mapped values above ``knee`` towards ``white`` (and
        the mirrored toe), unit scale; None: no roll-off (the table may then
        leave [0, 255]).

    Returns
    -------
    lut : (C, 256) float32 ndarray
        Mapped 8-bit level per channel (C = 1 for grey frames).
    ratio : float
        The estimated gain at the secondary's median level (lut / level,
        averaged over channels): the exposure ratio on the sample scale.

    Raises
    ------
    InvalidInputError
        Mismatched frames, bad method or missing exposure values.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.exposure import intensity_mapping
    >>> rng = np.random.default_rng(1)
    >>> dark = rng.integers(0, 100, (64, 64, 3)).astype(np.uint8)
    >>> bright = (dark * 2).astype(np.uint8)          # the same scene, twice the gain
    >>> lut, ratio = intensity_mapping(dark, bright, knee=None)
    >>> round(ratio, 1), bool(np.abs(lut[:, 10:90] - 2 * np.arange(10, 90)).max() <= 2)
    (2.0, True)
    """
    s = _frame(secondary, "secondary")
    pr = _frame(primary, "primary")
    if s.shape != pr.shape:
        raise InvalidInputError(f"secondary: shape {s.shape} does not match the primary's {pr.shape}")
    choice_param("method", method, ("histogram", "joint", "ratio", "exposure", "none"))
    gamma = float_param("gamma", gamma, 0.1, 10.0)
    if exposure_values is not None:
        if not isinstance(exposure_values, (tuple, list)) or len(exposure_values) != 2:
            raise InvalidInputError(f"exposure_values: expected (EV_primary, EV_secondary), got {exposure_values!r}")
        exposure_values = (float_param("exposure_values", exposure_values[0], -EV_LIMIT, EV_LIMIT),
                           float_param("exposure_values", exposure_values[1], -EV_LIMIT, EV_LIMIT))
    if knee is not None:
        knee = float_param("knee", knee, 0.0, 1.0)
        white = float_param("white", white, 0.0, 1.0)
        if white <= knee:
            raise InvalidInputError(f"white: must exceed knee ({knee}), got {white}")
    vmask = None
    if valid is not None:
        vmask = np.ascontiguousarray(as_array(valid, "valid"), dtype=bool)
        if vmask.shape != s.shape[:2]:
            raise InvalidInputError(f"valid: expected shape {s.shape[:2]}, got {vmask.shape}")
    g, ratio = _mapping(s, pr, method, vmask, exposure_values, gamma)
    if knee is not None:
        g = _rolloff(g, 255.0 * float(knee), 255.0 * float(white))[0]
    return np.ascontiguousarray(g, dtype=np.float32), ratio


def _mapping(
    s: np.ndarray,
    pr: np.ndarray,
    method: str,
    vmask: np.ndarray | None,
    exposure_values: tuple[float, float] | None,
    gamma: float,
    histograms: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, float]:
    """:func:`intensity_mapping` on validated frames, before the roll-off:
    the (C, 256) float64 table and the gain at the secondary's median.
    ``histograms``: the (secondary, primary) channel histograms when they
    are already counted (the fusion engine counts them in its detection
    pass); only used without ``vmask``."""
    s8, p8 = _as_u8(s), _as_u8(pr)
    if s8.ndim == 2:
        s8, p8 = s8[:, :, None], p8[:, :, None]
    c = s8.shape[2]
    lv = np.arange(256, dtype=np.float64)
    if method == "none":
        g = np.tile(lv, (c, 1))
    elif method == "exposure":
        if exposure_values is None or len(exposure_values) != 2:
            raise InvalidInputError("exposure_values: method='exposure' needs (EV_primary, EV_secondary)")
        gain = 2.0 ** ((float(exposure_values[1]) - float(exposure_values[0])) / float(gamma))
        g = np.tile(lv * gain, (c, 1))
    else:
        if method == "joint":
            ys = [_luma(np.ascontiguousarray(x)) for x in (s8 if c == 3 else s8[:, :, 0], p8 if c == 3 else p8[:, :, 0])]
            both = (ys[0] > 8 / 255) & (ys[0] < 247 / 255) & (ys[1] > 8 / 255) & (ys[1] < 247 / 255)
            if vmask is not None:
                both &= vmask
            rows = [_imf_joint(s8[:, :, k], p8[:, :, k], both) for k in range(c)]
        else:
            if vmask is None and histograms is not None:
                hs = np.asarray(histograms[0], dtype=np.float64)
                hp = np.asarray(histograms[1], dtype=np.float64)
            elif vmask is None:
                hs = _core.channel_histograms(np.ascontiguousarray(s8)).astype(np.float64)
                hp = _core.channel_histograms(np.ascontiguousarray(p8)).astype(np.float64)
            else:
                hs = np.stack([np.bincount(s8[:, :, k][vmask], minlength=256) for k in range(c)]).astype(np.float64)
                hp = np.stack([np.bincount(p8[:, :, k][vmask], minlength=256) for k in range(c)]).astype(np.float64)
            rows = [_imf_histogram(hs[k], hp[k]) for k in range(c)]
            if method == "ratio":
                gains: list[float | None] = []
                for k, r in enumerate(rows):
                    if r is None:
                        gains.append(None)
                        continue
                    w = hs[k][1:].copy()
                    ratio_k = r[1:] / lv[1:]
                    order = np.argsort(ratio_k)
                    cw = np.cumsum(w[order])
                    gains.append(float(ratio_k[order][np.searchsorted(cw, cw[-1] / 2)]) if cw[-1] > 0 else None)
                rows = [None if gk is None else lv * gk for gk in gains]
        good = [r for r in rows if r is not None]
        if not good:
            fallback = lv
        else:
            fallback = np.mean(good, axis=0)
        g = np.stack([r if r is not None else fallback for r in rows])
    # the gain at the secondary's median level, before the roll-off
    hs_all: np.ndarray
    if method in ("histogram", "ratio") and vmask is None:
        hs_all = hs
    elif histograms is not None and vmask is None:
        hs_all = histograms[0]
    else:
        hs_all = _core.channel_histograms(np.ascontiguousarray(s8))
    hist = np.asarray(hs_all).sum(axis=0)
    lvl = int(min(max(int(np.searchsorted(np.cumsum(hist), hist.sum() / 2.0)), 1), 255))
    return g, float(np.mean(g[:, lvl]) / lvl)




def phase_correlation(reference: Any, moving: Any, *, upsample: bool = True) -> tuple[float, float, float]:
    """Global translation between two frames by phase correlation.

    Both frames (grey, or their luma) are windowed with a Hann window; the
    peak of the inverse FFT of the normalised cross-power spectrum gives the
    shift, refined to sub-pixel by a 3-point parabola per axis.

    Parameters
    ----------
    reference, moving : (M, N) or (M, N, 3) array_like
        Same shape.
    upsample : bool, keyword-only
        Sub-pixel refinement.

    Returns
    -------
    (dy, dx, response) : tuple of float
        ``moving`` shifted by (dy, dx) matches ``reference`` (so the matrix
        [[1, 0, dx], [0, 1, dy], [0, 0, 1]] maps moving onto reference);
        ``response`` is the peak height in (0, 1], a confidence.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.exposure import phase_correlation
    >>> rng = np.random.default_rng(2)
    >>> ref = rng.random((64, 80))
    >>> mov = np.roll(ref, (3, -5), axis=(0, 1))
    >>> dy, dx, r = phase_correlation(ref, mov)
    >>> round(dy), round(dx)
    (-3, 5)
    """
    a, b = _frame(reference, "reference"), _frame(moving, "moving")
    if a.shape != b.shape:
        raise InvalidInputError(f"moving: shape {b.shape} does not match the reference's {a.shape}")
    fa = _luma(a).astype(np.float64)
    fb = _luma(b).astype(np.float64)
    h, w = fa.shape
    win = np.outer(np.hanning(h), np.hanning(w)) if h > 1 and w > 1 else np.ones((h, w))
    A = np.fft.rfft2((fa - fa.mean()) * win)
    B = np.fft.rfft2((fb - fb.mean()) * win)
    cross = A * np.conj(B)
    mag = np.abs(cross)
    cross = np.where(mag > 1e-12, cross / np.maximum(mag, 1e-12), 0)
    r = np.fft.irfft2(cross, s=(h, w))
    iy, ix = np.unravel_index(int(np.argmax(r)), r.shape)
    peak = float(r[iy, ix])

    def sub(vm: float, v0: float, vp: float) -> float:
        d = vm - 2 * v0 + vp
        return 0.0 if abs(d) < 1e-12 else float(np.clip(0.5 * (vm - vp) / d, -0.5, 0.5))

    dy, dx = float(iy), float(ix)
    if upsample:
        dy += sub(r[(iy - 1) % h, ix], r[iy, ix], r[(iy + 1) % h, ix]) if h > 2 else 0.0
        dx += sub(r[iy, (ix - 1) % w], r[iy, ix], r[iy, (ix + 1) % w]) if w > 2 else 0.0
    if dy > h / 2:
        dy -= h
    if dx > w / 2:
        dx -= w
    return dy, dx, max(min(peak, 1.0), 0.0)


def _warp(image: np.ndarray, matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from ..geometry import warp_homography

    out, valid = warp_homography(image, matrix, border="replicate", return_valid=True)
    return np.ascontiguousarray(out), np.asarray(valid, dtype=bool)
