"""Filters: Lee's sigma filter.

Images are ``(M, N)`` or ``(M, N, C)`` arrays (keyword-only ``channel_axis``
for other layouts), uint8 (0-255), uint16 (0-65535) or float (0-1); outputs
have the input's shape and dtype. The work runs in chromaseg's thread pool
with the interpreter released.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from . import _core
from ._validate import as_array, channels_last, int_param, restore_channel_axis, sample_dtype

__all__ = ["sigma_filter"]


def sigma_filter(
    image: Any,
    half_window: int = 6,
    sigma: float = 8.0,
    *,
    range_factor: float = 2.0,
    min_fraction: float = 0.09,
    min_count: int | None = None,
    fallback: Literal["keep", "neighbour_mean"] = "keep",
    iterations: int = 1,
    channel_axis: int | None = -1,
) -> np.ndarray:
    """Lee's sigma filter, channel by channel.

    Each pixel p becomes the mean of the pixels q of its
    ``(2w+1) × (2w+1)`` window with ``|I(q) - I(p)| <= range_factor * sigma``
    (p included), when there are enough of them; otherwise the fallback
    applies. The window is truncated at the image border (no padding: a
    padded value would count as in range).

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
        uint8, uint16 or float in [0, 1].
    half_window : int
        w; the window is (2w+1) × (2w+1). Default 6 (13 × 13, the
        grey-regions paper).
    sigma : float
        Noise standard deviation on the 8-bit scale (0-255) whatever the
        dtype. Default 8 (the paper).
    range_factor : float
        Δ = range_factor · σ; 2 is Lee's two-sigma range.
    min_fraction : float
        The mean is taken when the in-range pixels are at least this
        fraction of the (truncated) window, the centre included. Default
        0.09 (the paper's "9 %" read as Lee's small count; see the algorithm
        sheet's decisions).
    min_count : int, optional
        Instead of ``min_fraction``: at least this many in-range pixels
        besides the centre (Lee's K).
    fallback : {"keep", "neighbour_mean"}
        ``"keep"`` leaves the pixel (the paper); ``"neighbour_mean"`` takes
        the mean of its in-image 8-neighbours (Lee's spot-noise rule; see
        Notes for WhiteboxTools).
    iterations : int
        Number of passes.
    channel_axis : int or None, optional
        Channel axis of a 3-D image (keyword-only).

    Returns
    -------
    ndarray
        Same shape and dtype as ``image``; integer means are rounded half up.

    Notes
    -----
    Two exact kernels serve uint8 images, chosen by a cost model measured
    on x86-64 (both give identical results): for small windows a direct
    scan of the (2w+1)² offsets vectorised over 32 (AVX2) or 16 (SSE2)
    pixels of a row, exact while Δ = ⌊range_factor · sigma⌋ ≤ 126 (about
    0.6 ms for a 640×480 channel with w = 6 on two cores); for large windows
    sliding column histograms (Huang 1979; Perreault & Hébert 2007), whose
    work per pixel does not grow with the window. Other dtypes and other
    platforms use the direct scalar loop (uint16, float) or the histograms
    (uint8).

    WhiteboxTools' ``LeeSigmaFilter`` (filter size ``2w+1``, ``sigma``,
    ``m``) uses the range ``[z - sigma, z + sigma]`` and accepts the mean
    when more than ``m`` pixels (centre included) are in range, else takes
    the mean of the 8 immediate in-image neighbours. It is reproduced,
    rounded half up to the input dtype, by
    ``sigma_filter(image, w, sigma, range_factor=1.0, min_count=m,
    fallback="neighbour_mean")``.

    References
    ----------
    J.-S. Lee, "Digital image smoothing and the sigma filter", CVGIP 24(2),
    1983, 255-269.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.filters import sigma_filter
    >>> img = np.full((5, 5), 100, np.uint8); img[2, 2] = 104; img[0, 0] = 200
    >>> out = sigma_filter(img, half_window=1)
    >>> int(out[2, 2]), int(out[0, 0])
    (100, 200)
    """
    arr = as_array(image, "image")
    two_d = arr.ndim == 2
    a = sample_dtype(channels_last(arr, channel_axis), "image", unit_floats=True)
    half_window = int_param("half_window", half_window, 0)
    iterations = int_param("iterations", iterations, 0)
    if min_count is not None:
        min_count = int_param("min_count", min_count, 0)
    out = _core.sigma_filter(
        a,
        half_window,
        float(sigma),
        float(range_factor),
        float(min_fraction),
        min_count,
        fallback,
        iterations,
    )
    if two_d:
        return out[:, :, 0]
    return restore_channel_axis(out, -1 if channel_axis is None else channel_axis)
