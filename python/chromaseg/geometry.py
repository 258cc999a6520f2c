"""Geometric transforms: the perspective (homography) warp.

The work runs natively in chromaseg's thread pool with the interpreter
released.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from . import _core
from ._validate import as_array, channels_last
from .errors import InvalidDtypeError, InvalidInputError

__all__ = ["warp_homography"]


def warp_homography(
    image: Any,
    matrix: Any,
    *,
    output_shape: tuple[int, int] | None = None,
    border: Literal["constant", "replicate"] = "constant",
    return_valid: bool = False,
) -> Any:
    """Warp an image by a homography (perspective transform), bilinear.

    Each destination pixel (x, y) takes the source value at
    H^-1 (x, y, 1), bilinearly interpolated; ``matrix`` maps source to
    destination coordinates, like ``cv2.warpPerspective`` without
    ``WARP_INVERSE_MAP``.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        Source image, channels last (any number of channels); uint8,
        uint16, float32 or float64 (float16 becomes float32). Float values
        need not lie in [0, 1] but must be finite.
    matrix : (3, 3) array_like
        Homography from source (x = column, y = row) to destination
        coordinates; any non-zero scale. Must be finite and invertible.
    output_shape : (int, int), optional
        Destination ``(rows, cols)`` (keyword-only); default the source's.
    border : {'constant', 'replicate'}, optional
        Taps outside the source are 0 (``'constant'``, cv2.BORDER_CONSTANT
        with value 0) or the nearest edge pixel (``'replicate'``,
        cv2.BORDER_REPLICATE).
    return_valid : bool, optional
        Also return the validity mask (keyword-only).

    Returns
    -------
    warped : (rows, cols) or (rows, cols, C) ndarray
        Same dtype and channel layout as ``image``.
    valid : (rows, cols) ndarray of bool
        Only with ``return_valid``: True where every tap with a non-zero
        weight lies inside the source (the source point is in
        [0, N - 1] x [0, M - 1]), so the value does not depend on the
        border rule.

    Raises
    ------
    InvalidInputError
        Wrong shapes, an empty image or output, a singular or non-finite
        matrix, NaN or infinite samples, an unknown border.
    InvalidDtypeError
        Unsupported dtype (bool, signed integers, complex, ...).

    Notes
    -----
    Pixel centres are at integer coordinates (OpenCV's convention).
    Coordinates and weights are computed in float64; integer outputs are
    rounded half to even and saturated. Against OpenCV 5's
    ``warpPerspective(..., flags=INTER_LINEAR)``, which interpolates in
    float32, uint8 results are identical on almost all pixels and within
    +-1 on the others; OpenCV 4 quantised coordinates to 1/32 pixel
    (``INTER_BITS = 5``) with fixed-point weights, so it differs from both
    by a few levels on sharp detail. Points at infinity (the third
    homogeneous coordinate is 0) count as outside the source.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.geometry import warp_homography
    >>> img = np.arange(12, dtype=np.uint8).reshape(3, 4)
    >>> shift = [[1, 0, 1], [0, 1, 0], [0, 0, 1]]  # one pixel to the right
    >>> out, valid = warp_homography(img, shift, return_valid=True)
    >>> out
    array([[ 0,  0,  1,  2],
           [ 0,  4,  5,  6],
           [ 0,  8,  9, 10]], dtype=uint8)
    >>> valid[0]
    array([False,  True,  True,  True])
    >>> warp_homography(img, shift, border="replicate")[:, 0]
    array([0, 4, 8], dtype=uint8)
    """
    a = as_array(image, "image")
    two_d = a.ndim == 2
    a = channels_last(a, -1, "image")
    if a.dtype == np.float16:
        a = a.astype(np.float32)
    elif a.dtype.kind == "f" and a.dtype not in (np.float32, np.float64):
        a = a.astype(np.float64)
    if a.dtype not in (np.uint8, np.uint16, np.float32, np.float64):
        raise InvalidDtypeError(f"image: expected dtype uint8, uint16, float32 or float64, got {a.dtype}")
    if a.size == 0:
        raise InvalidInputError(f"image: the image is empty (shape {a.shape})")
    m = as_array(matrix, "matrix")
    if m.shape != (3, 3):
        raise InvalidInputError(f"matrix: expected shape (3, 3), got {m.shape}")
    if m.dtype.kind not in "uif":
        raise InvalidInputError(f"matrix: expected real numbers, got dtype {m.dtype}")
    m = m.astype(np.float64)
    if output_shape is None:
        out_h, out_w = a.shape[0], a.shape[1]
    else:
        try:
            out_h, out_w = (int(v) for v in output_shape)
            ok = all(not isinstance(v, (bool, np.bool_)) and int(v) == v for v in output_shape)
        except (TypeError, ValueError):
            ok = False
        if not ok or out_h < 1 or out_w < 1:
            raise InvalidInputError(f"output_shape: expected (rows, cols) of positive ints, got {output_shape!r}")
    if border not in ("constant", "replicate"):
        raise InvalidInputError(f"border: expected 'constant' or 'replicate', got {border!r}")
    if not isinstance(return_valid, (bool, np.bool_)):
        raise InvalidInputError(f"return_valid: expected a bool, got {return_valid!r}")
    out, valid = _core.warp_homography(a, m.tolist(), out_h, out_w, border, bool(return_valid))
    if two_d:
        out = out[:, :, 0]
    return (out, valid) if return_valid else out
