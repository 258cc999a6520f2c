"""Grey-region detection: the surgical-instrument pipeline.

Doignon, Nageotte and de Mathelin's method (IROS 2004, their Fig. 1), every
stage a public function, assembled by :func:`segment`:

1. :func:`deinterlace` — optional, one video field, line-doubled back.
2. :func:`grey_maps` — colour purity S' = 1 − min/max (the paper) or
   chromaseg's scene chroma, as an 8-bit image, and the *meaningless*
   pixels: high intensity (the paper) and dark (chromaseg); the dark
   surround of a circular optic is outside the view (:func:`field_of_view`).
3. :func:`chromaseg.filters.sigma_filter` on the 8-bit feature.
4. :func:`chromaseg.threshold.histogram` over meaningful pixels, Gaussian
   smoothing (σ = 2 bins), :func:`chromaseg.threshold.recursive_otsu` toward
   low values, "until no new peak is found" (at most 3 levels).
5. Minor-region removal (:func:`chromaseg.regions.remove_small_objects`,
   :func:`~chromaseg.regions.remove_small_holes`), connected components
   (:func:`chromaseg.regions.label`), :func:`border_ratios` (the paper's ρ:
   the share of a region's contour on the image border), the choice of the
   candidates, :func:`chromaseg.regions.seeded_region_growing`.
6. :func:`chromaseg.filters.boundary_band` around the region, edges (the
   region's contour, or Di Zenzo colour edges as in the paper:
   :func:`chromaseg.edges.di_zenzo`, :func:`~chromaseg.edges.color_canny`),
   the Hough transform (:func:`chromaseg.edges.hough_line_points`) and
   :func:`fit_line_pair` (robust fits, :func:`chromaseg.edges.fit_line`).

:data:`PAPER` is the paper's configuration; :data:`DEFAULT` is chromaseg's.
It differs where it measured better on the EndoVis 2015 frames (see
``docs/evaluation.md``; the defaults were chosen on those same frames, there
is no held-out set): the scene-chroma feature (dark grey and black shafts
have a noisy purity), dark pixels and the optic's black surround excluded
and a 3 px margin inside the view, a smaller sigma-filter window (w = 4,
σ = 12), every candidate that touches the border with ρ <= 0.35, at least
1 % of the view and a sharp contour (several instruments), region growing in
an opponent colour space at half resolution from the grey cores against
chromatic background seeds, holes filled, and the shaft lines taken from the
grown region's outer contour and moved onto the colour edges next to it.

Beyond the paper (its last step, "the 3-D localization of the insertion
point"): :func:`cylinder_axis` turns a line pair into the shaft's 3-D axis
given the intrinsics (:class:`Intrinsics`, optional lens undistortion) and
the shaft radius; :func:`intersect_lines_2d`, :func:`intersect_lines_3d`,
:func:`intersect_planes` and the online :class:`InsertionPointEstimator`
give the insertion point, which :class:`InstrumentTracker` estimates as it
goes and can use to constrain the line search. They live in
``chromaseg._instrument_pose``, whose docstring says what is observable with
a static or moving endoscope.

The package's modules, by role: ``params`` (:class:`InstrumentParams`,
:data:`PAPER`, :data:`DEFAULT`), ``stages`` (the per-pixel stages),
``candidates`` (regions and growing), ``lines`` (the line pair),
``result`` (the result objects), ``pipeline`` (:func:`segment`),
``drawing`` (:func:`overlay`) and ``tracker`` (:class:`InstrumentTracker`).
:func:`segment` checks the frame and the parameters once; the field of view,
the candidates of a level (components, ρ, area, elongation, contrast), the
growing with hole filling and each candidate's line search then run as one
native call each (``src/instrument/`` in the Rust core), the public stage
functions above being the same computations with their own checks.
"""

from __future__ import annotations

from .._instrument_pose import (
    CylinderAxis,
    InsertionPoint,
    InsertionPointEstimator,
    Intrinsics,
    Undistorter,
    cylinder_axis,
    intersect_lines_2d,
    intersect_lines_3d,
    intersect_planes,
    segment_distance,
)
from .drawing import overlay
from .lines import _angle_diff, _bisector, _distance_at, fit_line_pair
from .params import _RULES, DEFAULT, PAPER, Feature, InstrumentParams
from .pipeline import segment
from .result import Candidate, InstrumentResult, Line, LinePair
from .stages import GreyMaps, border_ratios, deinterlace, field_of_view, grey_feature, grey_maps, meaningless_mask
from .tracker import InstrumentTracker

__all__ = [
    "InstrumentParams",
    "PAPER",
    "DEFAULT",
    "Candidate",
    "Line",
    "LinePair",
    "InstrumentResult",
    "deinterlace",
    "GreyMaps",
    "grey_maps",
    "grey_feature",
    "meaningless_mask",
    "field_of_view",
    "border_ratios",
    "fit_line_pair",
    "segment",
    "overlay",
    "InstrumentTracker",
    "Undistorter",
    "Intrinsics",
    "CylinderAxis",
    "cylinder_axis",
    "InsertionPoint",
    "intersect_lines_2d",
    "intersect_lines_3d",
    "intersect_planes",
    "InsertionPointEstimator",
    "segment_distance",
]
