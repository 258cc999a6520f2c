"""Image pyramids and Laplacian pyramid blending (Burt & Adelson 1983).

REDUCE and EXPAND are exactly OpenCV's ``cv2.pyrDown`` / ``cv2.pyrUp`` on
float32 (to float rounding): the 5-tap binomial ``[1 4 6 4 1] / 16``,
BORDER_REFLECT_101, output sizes ``((M + 1) // 2, (N + 1) // 2)``. Images
are ``(M, N)`` or ``(M, N, C)`` arrays; every result is float32. The work
runs in chromaseg's thread pool with the interpreter released.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from . import _core
from ._validate import _describe, as_array, channels_last, int_param, restore_channel_axis
from .errors import InvalidDtypeError, InvalidInputError

#: Most pyramid levels accepted (a 2**63-pixel side is 1 x 1 after 64 levels).
MAX_LEVELS = 64

__all__ = [
    "pyr_down",
    "pyr_up",
    "gaussian_pyramid",
    "laplacian_pyramid",
    "collapse_pyramid",
    "laplacian_blend",
]


def _float_image(image: Any, channel_axis: int | None, name: str = "image") -> tuple[np.ndarray, bool]:
    """A finite float32 C-contiguous ``(M, N)`` or ``(M, N, C)`` array
    (channels last) and whether the input was 2-D."""
    a = channels_last(image, channel_axis, name)
    if a.shape[0] == 0 or a.shape[1] == 0 or a.shape[2] == 0:
        raise InvalidInputError(f"{name}: the image is empty ({_describe(a)})")
    a = np.ascontiguousarray(a, dtype=np.float32)
    if not np.isfinite(a).all():
        raise InvalidInputError(f"{name}: samples must be finite (found NaN or infinity)")
    two_d = np.ndim(as_array(image, name)) == 2
    return (a[:, :, 0] if two_d else a), two_d


def _restore(out: np.ndarray, two_d: bool, channel_axis: int | None) -> np.ndarray:
    if two_d or channel_axis is None:
        return out
    return restore_channel_axis(out, channel_axis)


def pyr_down(image: Any, *, channel_axis: int | None = None) -> np.ndarray:
    """REDUCE: blur with the 5-tap binomial kernel and keep every second
    row and column (OpenCV's ``pyrDown``).

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        Any real dtype (computed in float32).
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only); required for 3-D input.

    Returns
    -------
    ndarray of float32
        Shape ``((M + 1) // 2, (N + 1) // 2)`` (plus channels).

    Raises
    ------
    InvalidInputError
        Not 2-D / 3-D, empty, non-finite samples, or a 3-D image without
        ``channel_axis``.
    InvalidDtypeError
        A non-numeric dtype.

    Notes
    -----
    ``out[y, x] = Σ w[i] w[j] image[r(2y + i), r(2x + j)]`` with
    ``w = [1, 4, 6, 4, 1] / 16`` and ``r`` the BORDER_REFLECT_101 index
    (``c b | a b c``); a one-pixel axis stays one pixel. Equal to
    ``cv2.pyrDown(image.astype(np.float32))`` to float rounding.

    References
    ----------
    P. J. Burt and E. H. Adelson, "The Laplacian pyramid as a compact image
    code", IEEE Trans. Commun. 31(4), 1983, 532-540.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.pyramid import pyr_down
    >>> pyr_down(np.ones((5, 6))).shape
    (3, 3)
    """
    a, two_d = _float_image(image, channel_axis)
    return _restore(_core.pyr_down_f32(a), two_d, channel_axis)


def _shape2(shape: Any) -> tuple[int, int]:
    try:
        h, w = shape
    except (TypeError, ValueError) as e:
        raise InvalidInputError(f"shape: expected (rows, cols), got {shape!r}") from e
    return int_param("shape[0]", h, 1, 2**40), int_param("shape[1]", w, 1, 2**40)


def pyr_up(image: Any, shape: Any, *, channel_axis: int | None = None) -> np.ndarray:
    """EXPAND: insert zeros between the samples and blur with 4 × the
    binomial kernel (OpenCV's ``pyrUp`` with an explicit destination size).

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        Any real dtype (computed in float32).
    shape : (int, int)
        Destination ``(rows, cols)``; each must satisfy
        ``|dst - 2 * src| <= dst % 2`` (``2 M``, or ``2 M ± 1`` when odd).
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only).

    Returns
    -------
    ndarray of float32
        Shape ``shape`` (plus channels).

    Raises
    ------
    InvalidInputError
        A bad ``shape``, besides the cases of :func:`pyr_down`.

    Notes
    -----
    Equal to ``cv2.pyrUp(image, dstsize=(cols, rows))`` on float32 to float
    rounding, including OpenCV's rule for odd sizes ``2 M + 1`` (the extra
    last row is the next even row with the reflected border, the extra last
    column repeats column ``2 N - 1``). OpenCV 5.1 leaves that column
    undefined for a one-column source; here it is the same repetition.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.pyramid import pyr_up
    >>> out = pyr_up(np.full((2, 3), 4.0), (4, 5))
    >>> out.shape, float(out.min()), float(out.max())
    ((4, 5), 4.0, 4.0)
    """
    h, w = _shape2(shape)
    a, two_d = _float_image(image, channel_axis)
    return _restore(_core.pyr_up_f32(a, h, w), two_d, channel_axis)


def gaussian_pyramid(image: Any, levels: int, *, channel_axis: int | None = None) -> list[np.ndarray]:
    """The Gaussian pyramid ``[G_0, ..., G_{levels-1}]``, ``G_0`` the
    image (as float32) and ``G_{l+1} = pyr_down(G_l)``.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
    levels : int
        Number of levels, base included (1 to :data:`MAX_LEVELS` = 64);
        levels past 1 × 1 repeat the 1 × 1 image.
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only).

    Returns
    -------
    list of ndarray of float32

    Raises
    ------
    InvalidInputError
        ``levels < 1``, besides the cases of :func:`pyr_down`.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.pyramid import gaussian_pyramid
    >>> [g.shape for g in gaussian_pyramid(np.zeros((5, 8)), 3)]
    [(5, 8), (3, 4), (2, 2)]
    """
    levels = int_param("levels", levels, 1, MAX_LEVELS)
    a, two_d = _float_image(image, channel_axis)
    pyr = [a]
    for _ in range(levels - 1):
        pyr.append(_core.pyr_down_f32(pyr[-1]))
    return [_restore(p, two_d, channel_axis) for p in pyr]


def laplacian_pyramid(image: Any, levels: int, *, channel_axis: int | None = None) -> list[np.ndarray]:
    """The Laplacian pyramid ``[L_0, ..., L_{levels-2}, G_top]`` with
    ``L_l = G_l - pyr_up(G_{l+1}, G_l.shape)`` (Burt & Adelson).

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
    levels : int
        Number of levels, top included (>= 1; 1 gives ``[image]``).
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only).

    Returns
    -------
    list of ndarray of float32
        The last element is the top of the Gaussian pyramid.

    Raises
    ------
    InvalidInputError
        As :func:`gaussian_pyramid`.

    Notes
    -----
    Unlike ``skimage.transform.pyramid_laplacian`` (``image - gaussian(image)``
    per level), this pyramid collapses back exactly:
    ``collapse_pyramid(laplacian_pyramid(x, n))`` equals ``x`` to float
    rounding.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.pyramid import laplacian_pyramid, collapse_pyramid
    >>> x = np.arange(35, dtype=np.float32).reshape(5, 7)
    >>> bool(np.allclose(collapse_pyramid(laplacian_pyramid(x, 3)), x, atol=1e-4))
    True
    """
    levels = int_param("levels", levels, 1, MAX_LEVELS)
    a, two_d = _float_image(image, channel_axis)
    g = [a]
    for _ in range(levels - 1):
        g.append(_core.pyr_down_f32(g[-1]))
    lap = [g[i] - _core.pyr_up_f32(g[i + 1], g[i].shape[0], g[i].shape[1]) for i in range(levels - 1)]
    lap.append(g[-1])
    return [_restore(p, two_d, channel_axis) for p in lap]


def collapse_pyramid(pyramid: Sequence[Any]) -> np.ndarray:
    """Collapse a Laplacian pyramid: ``S_top = L_top``,
    ``S_l = L_l + pyr_up(S_{l+1}, L_l.shape)``; returns ``S_0``.

    Parameters
    ----------
    pyramid : sequence of array_like
        Levels from the base to the top, channels (if any) last, each level
        a valid EXPAND size of the next (as :func:`laplacian_pyramid` gives).

    Returns
    -------
    ndarray of float32

    Raises
    ------
    InvalidInputError
        An empty sequence, levels of mismatched dimensions or channels, or
        sizes that are not EXPAND-compatible.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.pyramid import collapse_pyramid
    >>> collapse_pyramid([np.zeros((4, 4)), np.ones((2, 2))]).mean()
    np.float32(1.0)
    """
    if isinstance(pyramid, (np.ndarray, str, bytes)) or not isinstance(pyramid, Sequence) or len(pyramid) == 0:
        raise InvalidInputError(f"pyramid: expected a non-empty sequence of arrays, got {type(pyramid).__name__}")
    levels = []
    for i, p in enumerate(pyramid):
        a = as_array(p, f"pyramid[{i}]")
        levels.append(_float_image(a, -1 if a.ndim == 3 else None, f"pyramid[{i}]")[0])
    nd = {lv.ndim for lv in levels}
    if len(nd) != 1 or (levels[0].ndim == 3 and len({lv.shape[2] for lv in levels}) != 1):
        raise InvalidInputError("pyramid: every level must have the same dimensions and channels")
    s = levels[-1]
    for lv in reversed(levels[:-1]):
        s = lv + _core.pyr_up_f32(s, lv.shape[0], lv.shape[1])
    return s


def laplacian_blend(a: Any, b: Any, mask: Any, *, levels: int = 5, lut_a: Any = None) -> np.ndarray:
    """Blend two images under a soft mask with Laplacian pyramids
    (Burt & Adelson's multiresolution spline).

    Parameters
    ----------
    a, b : (M, N) or (M, N, C) array_like
        The same shape, channels last. Both uint8 (native 8-bit path) or
        both of another real dtype (computed in float32); mixed uint8 /
        other input is refused.
    mask : (M, N) array_like
        Weights of ``a`` in [0, 1] (bool allowed); ``1 - mask`` weighs ``b``.
        Shared by the channels.
    levels : int
        Pyramid levels including the base (>= 1; 1 is the per-pixel mix
        ``mask * a + (1 - mask) * b``). Capped at the count at which both
        sides reach 1 pixel, ``1 + max(ceil(log2 M), ceil(log2 N))`` (11
        for 640 × 480): further levels would repeat the 1 × 1 top.
    lut_a : array_like of float32, optional
        uint8 input only: a ``(256,)`` or ``(C, 256)`` table applied to ``a``
        per channel before blending (``A = lut_a[a]``, e.g. the radiometric
        alignment of a secondary exposure; values may exceed 255).

    Returns
    -------
    ndarray of float32
        Shape of ``a``; for uint8 input on the 0-255 scale, not rounded or
        clamped (``chromaseg._core.to_u8`` rounds half away from zero and
        clamps).

    Raises
    ------
    InvalidInputError
        Shape mismatches, empty images, ``levels < 1``, a mask outside
        [0, 1] or non-finite, non-finite float images, a bad ``lut_a``
        shape or ``lut_a`` with non-uint8 images.
    InvalidDtypeError
        Non-numeric dtypes, or one image uint8 and the other not.

    Notes
    -----
    With ``G^M`` the Gaussian pyramid of the mask and ``L^A``, ``L^B`` the
    Laplacian pyramids (:func:`laplacian_pyramid`), the blend is
    ``LS_l = G^M_l L^A_l + (1 - G^M_l) L^B_l`` collapsed with
    :func:`collapse_pyramid`. By linearity it is computed as
    ``B + collapse(G^M_l L^{A-B}_l)``, one pyramid instead of two; the
    results agree with the textbook formula to float rounding.

    References
    ----------
    P. J. Burt and E. H. Adelson, "A multiresolution spline with
    application to image mosaics", ACM TOG 2(4), 1983, 217-236.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.pyramid import laplacian_blend
    >>> a = np.full((8, 8), 200, np.uint8); b = np.zeros((8, 8), np.uint8)
    >>> out = laplacian_blend(a, b, np.ones((8, 8)), levels=3)
    >>> float(np.abs(out - 200).max()) < 1e-3
    True
    """
    levels = int_param("levels", levels, 1, MAX_LEVELS)
    xa, xb = as_array(a, "a"), as_array(b, "b")
    for name, x in (("a", xa), ("b", xb)):
        if x.ndim not in (2, 3):
            raise InvalidInputError(f"{name}: expected shape (M, N) or (M, N, C), got {_describe(x)}")
        if x.dtype == np.bool_ or x.dtype.kind not in "uif":
            raise InvalidDtypeError(f"{name}: expected an integer or float dtype, got {x.dtype}")
    if xa.shape != xb.shape:
        raise InvalidInputError(f"b: expected shape {xa.shape} to match a, got {xb.shape}")
    if xa.size == 0:
        raise InvalidInputError(f"a: the image is empty ({_describe(xa)})")
    u8 = xa.dtype == np.uint8
    if u8 != (xb.dtype == np.uint8):
        raise InvalidDtypeError(f"a, b: expected both uint8 or both non-uint8, got {xa.dtype} and {xb.dtype}")
    if u8:
        ca, cb = np.ascontiguousarray(xa), np.ascontiguousarray(xb)
    else:
        ca = np.ascontiguousarray(xa, dtype=np.float32)
        cb = np.ascontiguousarray(xb, dtype=np.float32)
        for name, x in (("a", ca), ("b", cb)):
            if not np.isfinite(x).all():
                raise InvalidInputError(f"{name}: samples must be finite (found NaN or infinity)")
    m = as_array(mask, "mask")
    if m.dtype != np.bool_ and m.dtype.kind not in "uif":
        raise InvalidDtypeError(f"mask: expected a float or boolean array, got dtype {m.dtype}")
    if m.shape != xa.shape[:2]:
        raise InvalidInputError(f"mask: expected shape {xa.shape[:2]} to match the image, got {m.shape}")
    m = np.ascontiguousarray(m, dtype=np.float32)
    lut = None
    if lut_a is not None:
        if not u8:
            raise InvalidInputError("lut_a: a lookup table applies to uint8 images only")
        t = as_array(lut_a, "lut_a")
        if t.dtype == np.bool_ or t.dtype.kind not in "uif":
            raise InvalidDtypeError(f"lut_a: expected a float array, got dtype {t.dtype}")
        lut = np.ascontiguousarray(t, dtype=np.float32)
    return _core.laplacian_blend(ca, cb, m, levels, lut)
