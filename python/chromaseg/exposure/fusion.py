"""Two-exposure fusion: :func:`fuse` and :class:`FusionResult`."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from .. import _core, filters
from .._validate import instance_param, real_array
from ..errors import InvalidDtypeError, InvalidInputError
from ._frames import _IDENTITY_LUT, _frame, _full_scale, _luma
from .alignment import _mapping, _rolloff, _soft_clip, _warp, phase_correlation
from .params import DEFAULT, FusionParams
from . import _engine
from .activity import fft_activities
from .saturation import SaturationMask, _activity_of, _detect




@dataclass(frozen=True)
class FusionResult:
    """The output of :func:`fuse`.

    Attributes
    ----------
    image : ndarray
        The restored frame, same shape and dtype as the primary (the primary
        itself, uncopied, when no restoration was needed).
    restored : bool
        Whether pixels were taken from the secondary.
    weights : (M, N) float32 ndarray or None
        Weight of the secondary at each pixel (None when not restored).
    saturation : SaturationMask
        The primary's saturation detection.
    lut : (C, 256) float32 ndarray or None
        The radiometric table applied to the secondary.
    ratio : float
        Estimated gain from the secondary's samples to the primary's (1 when
        not estimated).
    shift : (float, float) or None
        (dy, dx) of the geometric alignment, when one was estimated.
    timings : Mapping[str, float]
        Seconds per stage: "detect" (activity, median, mask), "align"
        (radiometric and geometric), "blend" (weights, pyramids, output).
    params : FusionParams
    """

    image: np.ndarray
    restored: bool
    weights: np.ndarray | None
    saturation: SaturationMask
    lut: np.ndarray | None
    ratio: float
    shift: tuple[float, float] | None
    timings: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    params: FusionParams = DEFAULT


def _kept(prim: np.ndarray, sat: SaturationMask, detect: float, p: FusionParams) -> FusionResult:
    """The result for a frame that needs no restoration: the primary itself."""
    return FusionResult(
        image=prim,
        restored=False,
        weights=None,
        saturation=sat,
        lut=None,
        ratio=1.0,
        shift=None,
        timings=MappingProxyType({"detect": detect, "align": 0.0, "blend": 0.0}),
        params=p,
    )


def _check_pair(primary: Any, secondary: Any) -> tuple[np.ndarray, np.ndarray]:
    p = _frame(primary, "primary")
    s = _frame(secondary, "secondary")
    if p.ndim != s.ndim:
        kinds = {2: "grey", 3: "colour"}
        raise InvalidInputError(
            f"secondary: a {kinds[s.ndim]} frame cannot be fused with a {kinds[p.ndim]} primary "
            f"(shapes {s.shape} and {p.shape})"
        )
    if p.shape != s.shape:
        raise InvalidInputError(f"secondary: shape {s.shape} does not match the primary's {p.shape}")
    if p.dtype != s.dtype:
        raise InvalidDtypeError(f"secondary: dtype {s.dtype} does not match the primary's {p.dtype}")
    return p, s


def _lowpass(x: np.ndarray, levels: int) -> np.ndarray:
    shapes = []
    y = x
    for _ in range(levels):
        if min(y.shape[0], y.shape[1]) < 2:
            break
        shapes.append(y.shape[:2])
        y = _core.pyr_down_f32(y)
    for shp in reversed(shapes):
        y = _core.pyr_up_f32(y, shp[0], shp[1])
    return y


def _output(x: np.ndarray, like: np.ndarray) -> np.ndarray:
    """The blended float32 result on the primary's scale → its dtype."""
    if like.dtype == np.uint8:
        out = _core.to_u8(np.ascontiguousarray(x))
    else:
        scale = _full_scale(like)
        y = np.clip(x / np.float32(255.0), 0.0, 1.0)
        y = np.nan_to_num(y, nan=0.0)
        out = np.round(y * scale).astype(like.dtype) if like.dtype == np.uint16 else y.astype(like.dtype)
    return out.reshape(like.shape)


def fuse(
    primary: Any,
    secondary: Any,
    params: FusionParams = DEFAULT,
    *,
    homography: Any = None,
    **overrides: Any,
) -> FusionResult:
    """Restore the saturated regions of ``primary`` from ``secondary``.

    Stages (each timed): the primary's saturation detection
    (:func:`saturation_mask`); if the frame needs restoration, the
    geometric alignment of the secondary (a given ``homography`` mapping
    secondary pixels onto primary pixels, or ``geometric="phase"``), its
    radiometric alignment (:func:`intensity_mapping`, applied with strength
    λ to the low-pass band or to every pixel, with a highlight roll-off), the
    weights (``weights="mask"``: the saturation mask where the secondary is
    not clipped, optionally feathered; ``"activity"``: :func:`fusion_weights`
    on the two frames' enhanced activities) and the Laplacian-pyramid blend
    (:func:`chromaseg.pyramid.laplacian_blend`). Pixels the secondary does
    not cover after warping keep the primary.

    Parameters
    ----------
    primary, secondary : (M, N) or (M, N, 3) array_like
        The two exposures, same shape and dtype (uint8, uint16 or float on
        [0, 1]). Either may be the brighter one.
    params : FusionParams
        :data:`DEFAULT` or :data:`PAPER`, or your own.
    homography : (3, 3) array_like, optional, keyword-only
        Maps the secondary's pixel coordinates onto the primary's.
    **overrides
        Parameters to change, by name.

    Returns
    -------
    FusionResult

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        Frames of different shapes, dtypes or kinds (grey / colour), NaN or
        infinite samples, bad parameters.

    Notes
    -----
    uint8 pairs run on the native fusion engine (``chromaseg._core.
    FusionEngine``): the pair is validated once here, then two native calls
    (the primary's detection, which also counts both frames' histograms for
    the radiometric table; the blend, whose last pass rolls off and rounds
    each row straight into the output) on a workspace holding every scratch
    plane and pyramid. ``fuse`` keeps up to four workspaces per thread, one
    per frame shape and set of parameters, so repeated calls allocate no
    scratch; :class:`ExposureFuser` keeps its own. uint16 and float frames
    run the same method composed from the public kernels; both give the
    same result bit for bit on uint8 frames.

    Constant, all-black or all-white frames are valid: a constant primary
    is wholly saturated if its level is past ``over_level`` /
    ``under_level``, and the result then comes from the secondary; a
    mid-grey constant primary needs no restoration. The output never holds
    NaN.

    References
    ----------
    J. Kim, A. Kim, "Light condition invariant visual SLAM via entropy based
    image fusion", URAI 2017. P. J. Burt, E. H. Adelson, "A multiresolution
    spline with application to image mosaics", ACM TOG 2(4), 1983.
    M. D. Grossberg, S. K. Nayar, "Determining the camera response from
    images: what is knowable?", IEEE PAMI 25(11), 2003.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.exposure import fuse
    >>> rng = np.random.default_rng(0)
    >>> ramp = np.linspace(0.1, 1.0, 128)[None, :, None]           # brighter to the right
    >>> scene = ramp * (0.8 + 0.2 * rng.random((96, 128, 1))) * np.ones(3)
    >>> bright = np.clip(scene * 400, 0, 255).astype(np.uint8)   # right half clipped
    >>> dark = np.clip(scene * 100, 0, 255).astype(np.uint8)
    >>> r = fuse(bright, dark)
    >>> r.restored, r.image.dtype, r.image.shape
    (True, dtype('uint8'), (96, 128, 3))
    >>> clipped = lambda x: float((x.mean(axis=2) >= 250).mean())
    >>> clipped(r.image) < clipped(bright)
    True
    """
    t0 = time.perf_counter()
    instance_param("params", params, FusionParams, allow_none=False)
    # FusionParams validates itself when it is made (replace() included)
    p = params.replace(**overrides) if overrides else params
    prim, sec = _check_pair(primary, secondary)
    mat = _homography(homography)
    if prim.dtype == np.uint8:
        return _fuse_engine(prim, sec, p, mat, t0, _engine.cached_engine(prim.shape, p))
    return _fuse_composed(prim, sec, p, mat, t0)


def _homography(homography: Any) -> np.ndarray | None:
    if homography is None:
        return None
    mat = real_array(homography, "homography")
    if mat.shape != (3, 3):
        raise InvalidInputError(f"homography: expected a finite (3, 3) matrix, got shape {mat.shape}")
    return mat


def _geometric(prim: np.ndarray, sec: np.ndarray, p: FusionParams, mat: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None, tuple[float, float] | None]:
    """The secondary warped onto the primary (a given homography, or the
    phase-correlation shift), the pixels it covers and the shift."""
    shift = None
    if mat is None and p.geometric == "phase":
        dy, dx, _ = phase_correlation(prim, sec)
        shift = (dy, dx)
        mat = np.array([[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]])
    if mat is None:
        return sec, None, shift
    warped, cover = _warp(sec, mat)
    return warped, cover, shift


def _protect(p: FusionParams, lut: np.ndarray | None, exceeds: bool, darkens: bool) -> tuple[float, float, bool] | None:
    """The roll-off of restored values (knee, top, highlights), or None."""
    if p.protect is not None and lut is not None and (exceeds or darkens):
        # roll restored values off instead of clipping them, in proportion
        # to the secondary's weight (the primary's own pixels are untouched)
        return (255.0 * p.protect, 255.0 * (p.protect + 0.6 * (1.0 - p.protect)), exceeds)
    return None


def _radiometric(sec: np.ndarray, prim: np.ndarray, p: FusionParams, cover: np.ndarray | None,
                 hists: tuple[np.ndarray, np.ndarray] | None) -> tuple[np.ndarray | None, float, bool, bool]:
    """The rolled-off radiometric table (or None), the estimated gain and
    whether the table was rolled off at the top / bottom."""
    if p.radiometric == "none" or p.alignment_strength <= 0:
        return None, 1.0, False, False
    raw, ratio = _mapping(sec, prim, p.radiometric, cover, p.exposure_values, p.gamma, hists)
    rolled, exceeds, darkens = _rolloff(raw, 255.0 * p.knee, 255.0 * p.white)
    return rolled.astype(np.float32), ratio, exceeds, darkens


def _restored(image: np.ndarray, w: np.ndarray, sat: SaturationMask, lut: np.ndarray | None, ratio: float,
              shift: tuple[float, float] | None, t: tuple[float, float, float, float], p: FusionParams) -> FusionResult:
    """The result of a restored frame; ``t`` = the start and the ends of
    detection, alignment and blending."""
    return FusionResult(
        image=image,
        restored=True,
        weights=w,
        saturation=sat,
        lut=lut,
        ratio=ratio,
        shift=shift,
        timings=MappingProxyType({"detect": t[1] - t[0], "align": t[2] - t[1], "blend": t[3] - t[2]}),
        params=p,
    )


def _fuse_engine(prim: np.ndarray, sec: np.ndarray, p: FusionParams, mat: np.ndarray | None, t0: float,
                 eng: Any) -> FusionResult:
    """:func:`fuse` of validated uint8 frames on the native engine: two
    calls (detection; blend), the radiometric table estimated between them
    from the histograms the detection counted."""
    need_hist = (p.radiometric in ("histogram", "ratio") and p.alignment_strength > 0
                 and mat is None and p.geometric == "none")
    acts: tuple[np.ndarray | None, np.ndarray | None] = (None, None)
    if p.method == "fft":
        acts = fft_activities(prim, sec if p.weights == "activity" else None, p.n, p.boundary)
    n_over, n_under, _ = eng.detect(prim, sec if need_hist else None, acts[0])
    over, under, act_p = eng.masks()
    size = over.size
    frac = (n_over + n_under) / size
    sat = SaturationMask(mask=over | under, over=over, under=under, activity=act_p, fraction=frac,
                         over_fraction=n_over / size, under_fraction=n_under / size,
                         needs_restoration=frac >= p.min_fraction and frac > 0)
    t1 = time.perf_counter()
    if not sat.needs_restoration:
        return _kept(prim, sat, t1 - t0, p)
    sec_w, cover, shift = _geometric(prim, sec, p, mat)
    if cover is not None and p.method == "fft" and p.weights == "activity":
        acts = (acts[0], fft_activities(sec_w, None, p.n, p.boundary)[0])
    hists = None
    if need_hist:
        hp, hs = eng.histograms()
        hists = (hs, hp)
    lut, ratio, exceeds, darkens = _radiometric(sec_w, prim, p, cover, hists)
    lam = float(p.alignment_strength)
    mode, table = "none", None
    if lut is not None:
        if p.alignment_band == "full":
            mode, table = "full", np.ascontiguousarray((1 - lam) * _IDENTITY_LUT + lam * lut, dtype=np.float32)
        else:
            mode, table = "base", np.ascontiguousarray(lam * (lut - _IDENTITY_LUT), dtype=np.float32)
    t2 = time.perf_counter()
    image, w = eng.blend(prim, sec_w, mode, table, acts[1], cover, _protect(p, lut, exceeds, darkens))
    return _restored(image, w, sat, lut, ratio, shift, (t0, t1, t2, time.perf_counter()), p)


def _fuse_composed(prim: np.ndarray, sec: np.ndarray, p: FusionParams, mat: np.ndarray | None, t0: float) -> FusionResult:
    """:func:`fuse` composed from the public kernels: the path of uint16 and
    float frames, and the reference the engine is tested against."""
    luma_p = _luma(prim)
    sat = _detect(prim, luma_p, p)
    act_p, over, under = sat.activity, sat.over, sat.under
    t1 = time.perf_counter()
    if not sat.needs_restoration:
        return _kept(prim, sat, t1 - t0, p)

    # geometric alignment
    shift = None
    cover = None
    if mat is None and p.geometric == "phase":
        dy, dx, _ = phase_correlation(prim, sec)
        shift = (dy, dx)
        mat = np.array([[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]])
    if mat is not None:
        sec, cover = _warp(sec, mat)

    # radiometric alignment
    lut, ratio, exceeds, darkens = _radiometric(sec, prim, p, cover, None)
    lam = float(p.alignment_strength)
    ident = _IDENTITY_LUT
    lut_a = None
    if prim.dtype == np.uint8:
        s3 = sec if sec.ndim == 3 else sec[:, :, None]
        b_img: np.ndarray = prim if prim.ndim == 3 else prim[:, :, None]
        if lut is None:
            a_img: np.ndarray = s3
        elif p.alignment_band == "full":
            a_img = s3
            lut_a = np.ascontiguousarray((1 - lam) * ident + lam * lut, dtype=np.float32)
        else:
            diff = _core.apply_lut(s3, np.ascontiguousarray(lam * (lut - ident), dtype=np.float32))
            low = _lowpass(diff, p.alignment_level)
            a_img = np.add(_core.apply_lut(s3, _IDENTITY_LUT), low, out=low)
            b_img = _core.apply_lut(np.ascontiguousarray(b_img), _IDENTITY_LUT)
    else:
        # uint16 / float frames: blend on the 8-bit scale in float32, the
        # table interpolated between its levels
        k = np.float32(255.0 / _full_scale(prim))
        s3f = sec.astype(np.float32) * k
        s3f = s3f if s3f.ndim == 3 else s3f[:, :, None]
        b_img = prim.astype(np.float32) * k
        b_img = b_img if b_img.ndim == 3 else b_img[:, :, None]
        if lut is None:
            a_img = s3f
        else:
            mapped = np.stack(
                [np.interp(s3f[:, :, c], np.arange(256), lut[min(c, lut.shape[0] - 1)]) for c in range(s3f.shape[2])],
                axis=-1,
            ).astype(np.float32)
            if p.alignment_band == "full":
                a_img = s3f + np.float32(lam) * (mapped - s3f)
            else:
                a_img = s3f + np.float32(lam) * _lowpass(np.ascontiguousarray(mapped - s3f), p.alignment_level)
        b_img = np.ascontiguousarray(b_img)
    t2 = time.perf_counter()

    # weights
    luma_s = _luma(sec)
    if p.weights == "mask":
        # the secondary replaces saturated pixels where it is not clipped itself
        m = (over & (luma_s < min(p.clip_high, 0.98))) | (under & (luma_s > max(p.clip_low, 0.02)))
        w = m.astype(np.float32)
        if p.feather > 0:
            w = np.clip(filters.gaussian_blur(w, p.feather), 0.0, 1.0).astype(np.float32)
    else:
        act_s = _activity_of(sec, luma_s, p)
        w = _core.fusion_weights(luma_p, luma_s, act_p, act_s, float(p.exposedness_sigma), float(p.activity_floor), float(p.clip_high), float(p.clip_low))
    if cover is not None:
        w = np.where(cover, w, np.float32(0.0)).astype(np.float32)
    w = np.ascontiguousarray(w, dtype=np.float32)
    if a_img.dtype == np.uint8 and b_img.dtype == np.uint8:
        blended = _core.laplacian_blend(a_img, b_img, w, int(p.levels), lut_a)
    else:
        blended = _core.laplacian_blend(
            np.ascontiguousarray(a_img, dtype=np.float32), np.ascontiguousarray(b_img, dtype=np.float32), w, int(p.levels), None
        )
    protect = _protect(p, lut, exceeds, darkens)
    if prim.dtype == np.uint8:
        b3 = blended if blended.ndim == 3 else blended[:, :, None]
        image = _core.finish_u8(np.ascontiguousarray(b3), w, protect).reshape(prim.shape)
    else:
        if protect is not None:
            soft = _soft_clip(blended, protect[0], protect[1], highlights=protect[2])
            wk = np.minimum(2.0 * w, 1.0)
            wk = wk[:, :, None] if blended.ndim == 3 else wk
            blended = (blended + wk * (soft - blended)).astype(np.float32)
        image = _output(blended, prim)
    return _restored(image, w, sat, lut, ratio, shift, (t0, t1, t2, time.perf_counter()), p)
