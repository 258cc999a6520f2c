"""Saturation detection and two-exposure fusion for light-invariant SLAM.

Kim and Kim's method ("Light condition invariant visual SLAM via entropy
based image fusion", 2017): two cameras side by side, one exposed 2–3 EV
below the other; where the primary frame has lost its information to over-
or under-exposure, the pixels are taken from the secondary frame and
blended across the boundary with Laplacian pyramids. Every stage is public:

1. :func:`activity` — the pixel activity of Ferraro et al. (entropy
   production under heat diffusion, the paper's eq. 14), with numpy's FFT as
   the paper computes it (``method="fft"``) or as the equivalent Gaussian
   blur minus the image in Rust (``method="spatial"``, the fast default).
2. :func:`saturation_mask` — the activity enhanced by a median filter, the
   near-zero-activity mask (threshold 0.1 on the normalised activity),
   split into over- and under-exposed parts by brightness, cleaned
   morphologically; a frame-level verdict.
3. :func:`intensity_mapping` — the radiometric alignment of the secondary
   frame onto the primary one (an intensity mapping function estimated from
   the two histograms, from pixels valid in both, or from given exposure
   values), so that restored pixels are photometrically consistent with the
   primary camera. :func:`phase_correlation` and
   :func:`chromaseg.geometry.warp_homography` align two side-by-side
   cameras geometrically.
4. :func:`fusion_weights` and :func:`chromaseg.pyramid.laplacian_blend`
   (Burt and Adelson) — :func:`fuse` assembles them and returns a
   :class:`FusionResult`.
5. :class:`ExposureFuser` for streams (skips frames that need no
   restoration, as the paper does) and the exposure-value helpers of the
   paper's eqs. 1–3 (:func:`exposure_value`, :func:`next_exposure_value`,
   :func:`secondary_exposure_value`).

:data:`PAPER` is the paper's configuration (FFT activity, binary saturation
mask, plain replacement, Laplacian blending); :data:`DEFAULT` is chromaseg's,
chosen on the brackets of ``docs/evaluation.md`` (soft activity-based
weights, histogram-based radiometric alignment of the low-frequency band,
the spatial activity). The choices are listed in each parameter's
description.
"""

from __future__ import annotations

from .activity import activity
from .alignment import intensity_mapping, phase_correlation
from .control import EV_LIMIT, exposure_ratio, exposure_time, exposure_value, next_exposure_value, secondary_exposure_value
from .fusion import FusionResult, fuse
from .params import _RULES, DEFAULT, PAPER, FusionParams  # noqa: F401 (_RULES: the field rules, read by tests)
from .saturation import SaturationMask, fusion_weights, saturation_mask
from .stream import ExposureFuser

__all__ = [
    "FusionParams",
    "PAPER",
    "DEFAULT",
    "SaturationMask",
    "FusionResult",
    "activity",
    "saturation_mask",
    "fusion_weights",
    "intensity_mapping",
    "phase_correlation",
    "fuse",
    "ExposureFuser",
    "exposure_value",
    "exposure_ratio",
    "next_exposure_value",
    "secondary_exposure_value",
    "exposure_time",
]

