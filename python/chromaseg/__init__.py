"""chromaseg: colour-image segmentation for robot vision under hard lighting.

Submodules
----------
color
    Purity, saturation, luminance, high-intensity mask, the 21 colorimetric
    invariants and the exponential transform.
edges
    Di Zenzo colour edges, colour Canny, Hough lines and robust line fits.
exposure
    Saturation detection and two-exposure fusion (fuse, ExposureFuser,
    activity, saturation_mask, intensity_mapping, exposure-value helpers).
filters
    Lee's sigma filter, Gaussian blur, median filter and binary morphology.
geometry
    Homography warp.
gnss
    GNSS line of sight from the sky mask: fisheye camera models, satellites
    from NMEA / RINEX, LOS / NLOS verdicts, skyline and sky-view factor.
instrument
    The grey-region surgical-instrument pipeline (segment, overlay,
    InstrumentTracker) and its stages.
io
    PNG / JPEG / TIFF reading and PNG writing.
metrics
    MEF-SSIM (single and multi-scale); recall, precision, F1, accuracy and
    MCC of a segmentation, per image and pooled, and its oracle score.
pyramid
    Burt–Adelson Gaussian and Laplacian pyramids and Laplacian blending.
regions
    Statistical Region Merging, the region adjacency graph, per-region
    histograms, connected components and seeded region growing.
sky
    Sky / not-sky region classification of fisheye frames (SkyClassifier,
    the 63 region descriptors, MSRC and KNN, learning databases).
texture
    Texture code images per channel: LBP and its mappings, CS-LBP, LTP,
    ILTP, LQP, 3D-LBP, OC-LBP, LDP, LPQ and SDH.
threshold
    Histograms, Otsu, separability and recursive Otsu.

Threads
-------
Kernels run in chromaseg's own thread pool with the interpreter released.
Its size is ``RAYON_NUM_THREADS`` if set, else one thread per core, and
:func:`set_num_threads` changes it. Results do not depend on it.
"""

from __future__ import annotations

import os as _os

import numpy as _np

from . import _core
from ._native import guard_native as _guard_native
from .errors import (
    ChromasegError,
    DatabaseError,
    DecodeError,
    ImageTooLargeError,
    EncodeError,
    InternalError,
    InvalidDtypeError,
    InvalidInputError,
)

__version__: str = _core.__version__

#: Most threads :func:`set_num_threads` accepts.
MAX_THREADS: int = 1024

_guard_native(_core)

__all__ = [
    "__version__",
    "set_num_threads",
    "get_num_threads",
    "ChromasegError",
    "InvalidInputError",
    "InvalidDtypeError",
    "DecodeError",
    "ImageTooLargeError",
    "EncodeError",
    "InternalError",
    "DatabaseError",
    "color",
    "edges",
    "exposure",
    "geometry",
    "gnss",
    "instrument",
    "metrics",
    "pyramid",
    "threshold",
    "filters",
    "io",
    "regions",
    "sky",
    "texture",
]


def set_num_threads(n: int | None) -> None:
    """Set the number of threads chromaseg's kernels use.

    Parameters
    ----------
    n : int or None
        Number of worker threads, 1 to :data:`MAX_THREADS` (1024), or None
        to restore the default (``RAYON_NUM_THREADS`` if set, else one per
        logical core). The pool is started at once.

    Raises
    ------
    InvalidInputError
        ``n`` is not None or an int in [1, MAX_THREADS], or the system
        cannot start that many threads (the previous setting is kept).

    Examples
    --------
    >>> import chromaseg
    >>> chromaseg.set_num_threads(1); chromaseg.get_num_threads()
    1
    >>> chromaseg.set_num_threads(None)
    """
    if n is None:
        _core.set_num_threads(0)
        return
    if isinstance(n, bool) or not isinstance(n, (int, _np.integer)) or not 1 <= n <= MAX_THREADS:
        raise InvalidInputError(f"n: expected an int in [1, {MAX_THREADS}] or None, got {n!r}")
    _core.set_num_threads(int(n))


def get_num_threads() -> int:
    """Number of threads chromaseg's kernels use."""
    return int(_core.get_num_threads())


# A fork()ed child has none of the parent's pool threads: rebuild the pool
# there instead of waiting on threads that do not exist.
if hasattr(_os, "register_at_fork"):
    _os.register_at_fork(after_in_child=_core._after_fork_child)

from . import (  # noqa: E402  (after the fork hook)
    color,
    edges,
    exposure,
    filters,
    geometry,
    gnss,
    instrument,
    io,
    metrics,
    pyramid,
    regions,
    sky,
    texture,
    threshold,
)
