"""Pixel activity (Ferraro et al.; Kim and Kim's eq. 14), spatial and FFT."""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from .. import _core
from .._validate import bool_param, choice_param, float_param
from ._frames import _frame, _full_scale, _luma
from .params import ActivityMethod, Boundary

_TWO_PI = 2.0 * math.pi




def _dct2_axis(x: np.ndarray, axis: int) -> np.ndarray:
    """Unnormalised DCT-II along one axis with one complex FFT of the same
    length (Makhoul 1980): the spectrum of the half-sample-symmetric
    extension, without building it."""
    x = np.moveaxis(x, axis, -1)
    n = x.shape[-1]
    v = np.concatenate([x[..., 0::2], x[..., 1::2][..., ::-1]], axis=-1)
    X = (np.fft.fft(v, axis=-1) * np.exp(-1j * np.pi * np.arange(n) / (2 * n))).real
    return np.moveaxis(X, -1, axis)


def _idct2_axis(X: np.ndarray, axis: int) -> np.ndarray:
    """The inverse of :func:`_dct2_axis` (a DCT-III, scaled)."""
    X = np.moveaxis(X, axis, -1)
    n = X.shape[-1]
    rev = np.concatenate([np.zeros(X.shape[:-1] + (1,)), X[..., :0:-1]], axis=-1)
    v = np.fft.ifft(np.exp(1j * np.pi * np.arange(n) / (2 * n)) * (X - 1j * rev), axis=-1).real
    x = np.empty_like(v)
    h = (n + 1) // 2
    x[..., 0::2] = v[..., :h]
    x[..., 1::2] = v[..., h:][..., ::-1]
    return np.moveaxis(x, -1, axis)


@functools.lru_cache(maxsize=16)
def _transfer(h: int, w: int, n: float, boundary: str) -> np.ndarray:
    """The transfer function e^{−N(u²+v²)} − 1 of one frame shape, computed
    once and cached (read-only): (M, N) for "mirror" (the DCT's
    frequencies πk/N, πl/M), (M, N//2 + 1) for "periodic" (``rfft2``'s)."""
    v: np.ndarray
    u: np.ndarray
    if boundary == "mirror":
        v = np.pi * np.arange(h) / h
        u = np.pi * np.arange(w) / w
    else:
        v = _TWO_PI * np.fft.fftfreq(h)
        u = _TWO_PI * np.fft.rfftfreq(w)
    symbol = np.expm1(-n * (v[:, None] ** 2 + u[None, :] ** 2))
    symbol.flags.writeable = False
    return symbol


def _activity_fft(f: np.ndarray, n: float, boundary: str) -> np.ndarray:
    """The paper's eq. 14 with numpy's FFT on (M, N) float planes, or a
    stack (K, M, N) of them transformed in one batched call.

    "periodic": ``rfft2`` of the frame as it is. "mirror": the FFT of the
    frame reflected to 2M × 2N, computed as a DCT-II per axis with FFTs of
    the original length (the symmetric extension's spectrum is real and
    even; frequencies πk/N, πl/M); equal to padding with
    ``np.pad(mode="symmetric")`` and ``fft2`` to ~1e-15, at a third of the
    cost. The transfer function is cached per shape (:func:`_transfer`)."""
    h, w = f.shape[-2:]
    x = f.astype(np.float64)
    symbol = _transfer(int(h), int(w), float(n), boundary)
    if boundary == "mirror":
        F = _dct2_axis(_dct2_axis(x, -2), -1)
        F *= symbol
        return (_idct2_axis(_idct2_axis(F, -1), -2) / _TWO_PI).astype(np.float32)
    a = np.fft.irfft2(np.fft.rfft2(x, axes=(-2, -1)) * symbol, s=(h, w), axes=(-2, -1)) / _TWO_PI
    return a.astype(np.float32)


def fft_activities(primary: np.ndarray, secondary: np.ndarray | None, n: float, boundary: str, *,
                   batched: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
    """The FFT activities of the lumas of one or two validated frames (the
    fusion engine's FFT path; the median is applied by the engine), with the
    transfer function cached per shape. ``batched``: both frames in one
    stacked real FFT call instead of two calls — measured slower with
    numpy's pocketfft on the 2-core machine (docs/benchmarks.md: 82 against
    69 ms for two 640×480 frames, mirror border), so off by default."""
    if secondary is None:
        return _activity_fft(_luma(primary).astype(np.float64), n, boundary), None
    if not batched:
        return (_activity_fft(_luma(primary).astype(np.float64), n, boundary),
                _activity_fft(_luma(secondary).astype(np.float64), n, boundary))
    both = np.stack([_luma(primary), _luma(secondary)]).astype(np.float64)
    a = _activity_fft(both, n, boundary)
    return np.ascontiguousarray(a[0]), np.ascontiguousarray(a[1])


def activity(
    image: Any,
    n: float = 5.0,
    *,
    method: ActivityMethod = "spatial",
    boundary: Boundary = "mirror",
    per_channel: bool = False,
    truncate: float = 4.0,
) -> np.ndarray:
    r"""Pixel activity: the change of each pixel during a heat diffusion of
    duration N (Ferraro et al.; Kim and Kim's eq. 14).

    .. math:: a = \mathcal{F}^{-1}\{\mathcal{F}\{f\}\,(e^{-N(u^2+v^2)} - 1)\} / 2\pi

    with f the frame on the unit scale (uint8 / 255, uint16 / 65535, floats
    as they are) and u, v angular frequencies in rad/pixel (numpy ``fftfreq``
    order × 2π), so that the diffusion equals a Gaussian blur of
    σ = √(2N) px: a = (G_σ * f − f) / 2π. It is negative on bright details,
    positive on dark ones and zero where the frame is flat — in particular
    on saturated plateaus.

    Parameters
    ----------
    image : (M, N) or (M, N, 3) array_like
        Frame. Colour frames use their Rec. 601 luma unless ``per_channel``.
    n : float
        Diffusion time N > 0.
    method : {"spatial", "fft"}, keyword-only
        "fft": numpy's real FFT (float64 inside), as the paper; "spatial":
        the sampled Gaussian of radius ⌈truncate·σ⌉ in Rust (float32), the
        fast path. They agree to ~1e-4 of the activity's range for N ≥ 1
        (the Gaussian's truncation and sampling).
    boundary : {"mirror", "periodic"}, keyword-only
        FFT border rule: "mirror" is the FFT of the frame reflected to
        2M × 2N (no flux across the border, sheet H.1), computed as a DCT-II
        per axis with same-length FFTs; "periodic" wraps around. The spatial
        path always mirrors (half-sample symmetric).
    per_channel : bool, keyword-only
        Return one activity per channel, (M, N, C).
    truncate : float, keyword-only
        Spatial path: kernel radius in σ.

    Returns
    -------
    (M, N) or (M, N, C) float32 ndarray

    Raises
    ------
    InvalidInputError, InvalidDtypeError
        Bad frame (shape, dtype, NaN) or parameter.

    References
    ----------
    M. Ferraro, G. Boccignone, T. Caelli, "Entropy-based representation of
    image information", Pattern Recognition Letters 23(12), 2002.
    J. Makhoul, "A fast cosine transform in one and two dimensions", IEEE
    Trans. ASSP 28(1), 1980 (the DCT by same-length FFTs).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.exposure import activity
    >>> f = np.zeros((32, 32), np.uint8); f[16, 16] = 255
    >>> a = activity(f, 1.0)
    >>> bool(a[16, 16] < 0 < a[16, 18]), bool(abs(activity(np.full((8, 8), 255, np.uint8))).max() < 1e-6)
    (True, True)
    >>> spatial, fft = activity(f, 5.0), activity(f, 5.0, method="fft")
    >>> bool(np.abs(spatial - fft).max() < 1e-4 * np.abs(fft).max() + 1e-6)
    True
    """
    a = _frame(image, "image")
    n = float_param("n", n, 1e-3, 1e4)
    choice_param("method", method, ("spatial", "fft"))
    choice_param("boundary", boundary, ("mirror", "periodic"))
    truncate = float_param("truncate", truncate, 0.5, 100.0)
    if bool_param("per_channel", per_channel) and a.ndim == 3:
        planes = [np.ascontiguousarray(a[:, :, c]) for c in range(a.shape[2])]
        return np.stack([_activity_plane(p, n, method, boundary, truncate) for p in planes], axis=-1)
    plane = _luma(a) if a.ndim == 3 else a
    return _activity_plane(plane, n, method, boundary, truncate)


def _activity_plane(p: np.ndarray, n: float, method: str, boundary: str, truncate: float) -> np.ndarray:
    if method == "fft":
        f = p.astype(np.float64) / _full_scale(p)
        return _activity_fft(f, n, boundary)
    if p.dtype == np.uint8:
        return _core.activity_spatial(p, float(n), 1.0 / 255.0, float(truncate))
    f32 = np.ascontiguousarray(p, dtype=np.float32)
    return _core.activity_spatial(f32, float(n), 1.0 / _full_scale(p), float(truncate))
