"""Sky / not-sky classification of fisheye images (El Merabet et al. 2017).

The pipeline of the paper's Algorithm 1, for an upward fisheye camera whose
users decide which GNSS satellites are in line of sight:

1. **Simplification** (:func:`simplify`): a colorimetric invariant of
   :func:`chromaseg.color.invariant` followed by the exponential transform
   (ET), both computed over the lens circle only. The paper's couple,
   affine normalisation + ET, is the default.
2. **Segmentation** (:func:`segment`): Statistical Region Merging of the
   simplified image (:func:`chromaseg.regions.srm`).
3. **Region descriptors** (:func:`region_descriptors`): one of the paper's
   63 histograms, :data:`DESCRIPTORS` -- 22 local colour histograms (RGB and
   the 21 invariants), 10 colour local texture histograms (a texture code
   image per RGB channel, :mod:`chromaseg.texture`) and 31 hybrids (RGB
   joined with each of the others) -- square-rooted and normalised so that
   the Bhattacharyya coefficient of two regions is their dot product.
4. **Classification** against learning databases (:class:`LearningDatabase`):
   the MSRC rule (:func:`msrc`, the mean of the K best similarities per
   class, eq. 7) or a K-nearest-neighbour vote with the same similarity
   (:func:`knn`), with K chosen by cross-validation.

:class:`SkyClassifier` bundles the pipeline: ``fit`` builds the database
from labelled images, ``predict`` returns a boolean sky mask, ``save`` /
``load`` keep it in a versioned ``.npz`` file that loads without pickle.

Beyond the paper (documented, each a parameter): SRM can run on a
half-resolution pyramid level of the simplified image (``scale``), regions
too small to carry a histogram are merged into their most similar
neighbour before classification (``min_size``), and a learned **pixel
refinement** (``refine``) re-labels each pixel from its colour given its
region's class, which recovers the sky seen through foliage that no region
boundary follows. :meth:`SkyClassifier.paper` is the paper's method;
``SkyClassifier()`` is chromaseg's default, chosen by cross-validation
(``docs/evaluation.md``).

Metrics (recall, precision, F1, accuracy, MCC, oracle scores) are in
:mod:`chromaseg.metrics`.

The subpackage's modules, by role: :mod:`~chromaseg.sky.params` (descriptor
names and ranges), :mod:`~chromaseg.sky.frontend` (lens ROI, simplification,
SRM), :mod:`~chromaseg.sky.descriptors` (region histograms),
:mod:`~chromaseg.sky.similarity` (Bhattacharyya, MSRC, KNN),
:mod:`~chromaseg.sky.database` (learning databases and their file format)
and :mod:`~chromaseg.sky.classifier` (:class:`SkyClassifier`); every public
name is importable from :mod:`chromaseg.sky` itself.

References
----------
Y. El Merabet, Y. Ruichek, S. Ghaffarian, Z. Samir, T. Boujiha, R. Touahni,
R. Messoussi, A. Sbihi, "Maximal similarity based region classification
method through local image region descriptors and Bhattacharyya coefficient
-based distance: application to horizon line detection using wide-angle
camera", Neurocomputing 265 (2017) 28-41.
"""

from __future__ import annotations

from ..errors import DatabaseError, InvalidDtypeError, InvalidInputError  # noqa: F401  (as before the split)
from .classifier import RegionPrediction, SkyClassifier, block_folds
from .database import FORMAT, FORMAT_VERSION, MAX_FILE_BYTES, ROI_POLICIES, LearningDatabase, region_targets
from .descriptors import RegionDescriptors, region_descriptors
from .frontend import lens_roi, segment, simplify
from .params import (
    COLOR_DESCRIPTORS,
    DESCRIPTORS,
    HYBRID_DESCRIPTORS,
    INVARIANT_RANGES,
    TEXTURE_DEFAULTS,
    TEXTURE_DESCRIPTORS,
    DescriptorInfo,
    descriptor_info,
)
from .similarity import MAX_K, bhattacharyya, knn, msrc

__all__ = [
    "COLOR_DESCRIPTORS",
    "TEXTURE_DESCRIPTORS",
    "HYBRID_DESCRIPTORS",
    "DESCRIPTORS",
    "INVARIANT_RANGES",
    "DescriptorInfo",
    "descriptor_info",
    "lens_roi",
    "simplify",
    "segment",
    "RegionDescriptors",
    "region_descriptors",
    "bhattacharyya",
    "msrc",
    "knn",
    "region_targets",
    "LearningDatabase",
    "RegionPrediction",
    "SkyClassifier",
    "block_folds",
    "FORMAT",
    "FORMAT_VERSION",
]
