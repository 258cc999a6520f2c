"""The sky classifier of :mod:`chromaseg.sky` (:class:`SkyClassifier`)."""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .. import _core, metrics
from .._validate import bool_param, choice_param, float_param, int_param, mask_array
from ..errors import DatabaseError, InvalidInputError
from .database import ROI_POLICIES, LearningDatabase, _canon, _read, _write, region_targets
from .descriptors import RegionDescriptors, region_descriptors
from .frontend import _roi, _segment_u8, _unit_rgb
from .params import COLOR_DESCRIPTORS, TEXTURE_DEFAULTS, TEXTURE_DESCRIPTORS, descriptor_info
from .similarity import _k, _search, _sparse_index, _SparseIndex

# ------------------------------------------------------------- classifier


@dataclass(frozen=True)
class RegionPrediction:
    """Output of :meth:`SkyClassifier.predict_regions`.

    ``labels`` is the segmentation, ``sky[r]`` the class of region r,
    ``scores[r]`` its (sky, other) scores (MSRC: mean similarities; KNN:
    vote fractions), ``counts[r]`` its number of valid pixels and ``roi``
    the valid pixels used (None = all).
    """

    labels: np.ndarray
    sky: np.ndarray
    scores: np.ndarray
    counts: np.ndarray
    roi: np.ndarray | None

    @property
    def mask(self) -> np.ndarray:
        """The region classes as a pixel mask (False outside the ROI)."""
        return _pixel_classes(self.labels, self.sky, self.roi)


def _pixel_classes(
    labels: np.ndarray, sky: np.ndarray, roi: np.ndarray | None, rgb: np.ndarray | None = None,
    table: np.ndarray | None = None, shift: int = 0,
) -> np.ndarray:
    """Native ``sky[labels]`` (through the refinement table when given), False outside ``roi``."""
    lab = np.ascontiguousarray(labels, dtype=np.uint32)
    out: np.ndarray = _core.pixel_classes(lab, np.ascontiguousarray(sky, dtype=bool), roi, rgb, table, shift)
    return out


def block_folds(n: int, folds: int = 5) -> list[np.ndarray]:
    """Split ``range(n)`` into ``folds`` contiguous blocks (test indices).

    Consecutive frames of one walk are nearly identical; random splits would
    put near-copies of a test frame in the training set. Contiguous blocks
    do not (except at block edges).

    Examples
    --------
    >>> from chromaseg.sky import block_folds
    >>> [b.tolist() for b in block_folds(7, 3)]
    [[0, 1], [2, 3], [4, 5, 6]]
    """
    n = int_param("n", n, 2, 2**40)
    folds = int_param("folds", folds, 2, n)
    edges = [i * n // folds for i in range(folds + 1)]
    return [np.arange(edges[i], edges[i + 1]) for i in range(folds)]


_CLASSIFIERS = ("msrc", "knn")


@dataclass(frozen=True)
class _Frame:
    """A labelled image segmented and described once."""

    rgb: np.ndarray
    roi: np.ndarray | None
    truth: np.ndarray
    labels: np.ndarray
    desc: RegionDescriptors
    sky: np.ndarray
    keep: np.ndarray


class SkyClassifier:
    """Sky / not-sky segmentation by region classification (Algorithm 1).

    Parameters
    ----------
    descriptor : str
        Region descriptor, one of :data:`DESCRIPTORS` (default ``"rgb"``,
        the joint 16³ RGB histogram).
    invariant : str or None
        Simplification invariant (default ``"affine"``, the paper's); None
        segments the RGB image.
    transform : {"exponential", None}
        Whether the ET follows the invariant (default yes, the paper's).
    q : float
        SRM coarseness (default 128; the paper's segmentation is Q = 32 at
        full scale).
    min_size : int or float
        Regions smaller than this many (segmented) pixels, or this fraction
        of the image, are merged into their most similar neighbour before
        classification (default 20; 0 is the paper's method).
    scale : {1, 2, 4}
        Segment a Gaussian-pyramid reduction of the simplified image (see
        :func:`segment`; default 2, a quarter of the pixels; 1 is the
        paper's full resolution).
    window : odd int, optional
        Local window of the ``affine`` / ``a1a2a3`` simplification (see
        :func:`chromaseg.color.invariant`); None (default) normalises over
        the whole image, which the ET then makes equivalent to RGB + ET.
    classifier : {"msrc", "knn"}
        The MSRC rule (default) or a KNN vote with the same similarity.
    k : int
        K of the rule (default 5). :meth:`cross_validate` chooses it.
    purity : float
        Learning regions whose majority class holds less than this fraction
        of their pixels are left out of the database (default 0.9).
    min_region : int
        Learning regions need at least this many valid pixels (default 300:
        on the 45 fisheye frames, 100, 200, 300 and 400 score within 0.05
        points of accuracy, and larger regions make a smaller, faster
        database).
    levels : int
        Quantisation levels per colour channel (default 16, the paper's).
    refine : bool
        Learn and apply the pixel refinement (default True): a table
        P(sky | colour, region class) over ``refine_levels``³ RGB bins,
        estimated in :meth:`fit` from the training pixels with the region
        classes of the learning segmentation (majority labels), and applied
        in :meth:`predict` to every pixel with its region's predicted class.
        It corrects pixels that no region boundary separates (sky through
        foliage). Each entry is (sky pixels + 2c) / (pixels + 2) for region
        class c: colours never seen keep their region's class.
    refine_levels : int
        Levels per RGB channel of the refinement table (power of two, 4-64;
        default 64, a 2 x 64³ table of float32, 2 MiB).
    texture_params : dict, optional
        Overrides of :data:`TEXTURE_DEFAULTS`.

    Notes
    -----
    The defaults are chromaseg's, chosen by 5-block cross-validation on the
    45 ``fisheye_gnss`` frames (``docs/evaluation.md``): the refinement,
    a finer SRM (Q = 128) on a half-resolution image, the merging of tiny
    regions and larger learning regions score higher than the paper's
    configuration (accuracy 95.1 % against 93.4 %) and run about 5x faster.
    :meth:`paper` returns the paper's configuration (Q = 32 at full
    resolution, no merging, no refinement, learning regions of 20+ pixels).

    Threads: every stage runs in chromaseg's own pool
    (:func:`chromaseg.set_num_threads`). The similarity search is native
    (an inverted index of the database by histogram bin, summed in float64
    over each region's nonzero bins), so ``predict`` does not depend on
    numpy's BLAS threads; on a machine shared with busy processes, those
    had made the former matrix product up to 50x slower.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import SkyClassifier
    >>> rng = np.random.default_rng(0)
    >>> def frame():
    ...     img = np.empty((32, 32, 3), np.uint8)
    ...     img[:16] = (110, 160, 230); img[16:] = (60, 90, 40)
    ...     img = np.clip(img + rng.normal(0, 6, img.shape), 0, 255).astype(np.uint8)
    ...     sky = np.zeros((32, 32), bool); sky[:16] = True
    ...     return img, sky
    >>> train = [frame() for _ in range(3)]
    >>> clf = SkyClassifier(k=1).fit([i for i, _ in train], [m for _, m in train])
    >>> img, truth = frame()
    >>> float((clf.predict(img) == truth).mean())
    1.0
    """

    def __init__(
        self,
        descriptor: str = "rgb",
        *,
        invariant: str | None = "affine",
        transform: Literal["exponential"] | None = "exponential",
        q: float = 128.0,
        min_size: int | float = 20,
        scale: int = 2,
        window: int | None = None,
        classifier: Literal["msrc", "knn"] = "msrc",
        k: int = 5,
        purity: float = 0.9,
        min_region: int = 300,
        levels: int = 16,
        refine: bool = True,
        refine_levels: int = 64,
        texture_params: dict[str, dict[str, Any]] | None = None,
    ) -> None:
        info = descriptor_info(descriptor)
        if invariant is not None and (not isinstance(invariant, str) or invariant.lower() not in COLOR_DESCRIPTORS):
            raise InvalidInputError(f"invariant: expected None or one of {', '.join(COLOR_DESCRIPTORS)}, got {invariant!r}")
        choice_param("transform", transform, ("exponential", None))
        choice_param("classifier", classifier, _CLASSIFIERS)
        q = float_param("q", q, 0.0, 1e12, low_open=True)
        refine_levels = choice_param("refine_levels", refine_levels, (4, 8, 16, 32, 64))
        levels = int_param("levels", levels, 2, 64)
        purity = float_param("purity", purity, 0.5, 1.0)
        min_region = int_param("min_region", min_region, 1, 2**40)
        ms = float_param("min_size", min_size, 0.0, 2.0**40)
        if not (ms.is_integer() or 0 < ms < 1):
            raise InvalidInputError(f"min_size: expected an int >= 0 or a fraction in (0, 1), got {min_size!r}")
        refine = bool_param("refine", refine)
        if texture_params is not None and (
            not isinstance(texture_params, dict) or any(k not in TEXTURE_DESCRIPTORS for k in texture_params)
            or any(not isinstance(v, dict) for v in texture_params.values())
        ):
            raise InvalidInputError(f"texture_params: expected {{texture name: {{parameter: value}}}}, got {texture_params!r}")
        self.descriptor = info.name
        self.invariant = None if invariant is None or invariant.lower() == "rgb" else invariant.lower()
        self.transform = transform
        self.q = float(q)
        self.min_size = min_size
        self.scale = int(choice_param("scale", scale, (1, 2, 4)))
        if window is not None and (int_param("window", window, 1, 1001) % 2 == 0):
            raise InvalidInputError(f"window: expected None or an odd int >= 1, got {window!r}")
        self.window = None if window is None else int(window)
        self.classifier = classifier
        self.k = _k(k)
        self.purity = float(purity)
        self.min_region = int(min_region)
        self.levels = int(levels)
        self.refine = bool(refine)
        self.refine_levels = int(refine_levels)
        self.texture_params = texture_params
        self.database = LearningDatabase(self.descriptor, self.descriptor_params())
        self.refine_table: np.ndarray | None = None
        #: How :meth:`fit` was told to find the valid pixels, used by default
        #: in :meth:`predict` / :meth:`predict_regions`: ``"none"`` (the whole
        #: image), ``"auto"`` (:func:`lens_roi` on each frame) or ``"mask"``
        #: (:attr:`roi_mask`, one fixed lens mask).
        self.roi_policy: str = "none"
        self.roi_mask: np.ndarray | None = None
        self._refine_counts = np.zeros((2, 2, 0), np.float64)

    @classmethod
    def paper(cls, descriptor: str = "rgb", **overrides: Any) -> SkyClassifier:
        """The paper's configuration: affine + ET, SRM Q = 32 at full
        resolution, no small-region merging, MSRC with K = 5 against
        learning regions of 20+ pixels, no pixel refinement."""
        kw: dict[str, Any] = {"q": 32.0, "min_size": 0, "scale": 1, "min_region": 20, "refine": False}
        kw.update(overrides)
        return cls(descriptor, **kw)

    # -- parameters -------------------------------------------------------

    def descriptor_params(self) -> dict[str, Any]:
        """The descriptor's parameters as the database records them."""
        info = descriptor_info(self.descriptor)
        p: dict[str, Any] = {}
        if "color" in info.kinds:
            p["levels"] = self.levels
        for part in info.parts:
            if part in TEXTURE_DESCRIPTORS:
                tp = dict(TEXTURE_DEFAULTS[part])
                if self.texture_params:
                    tp.update(self.texture_params.get(part, {}))
                p[part] = tp
        return _canon(p)

    def settings(self) -> dict[str, Any]:
        """Every constructor argument, as saved in a model file."""
        return _canon(
            {
                "descriptor": self.descriptor,
                "invariant": self.invariant,
                "transform": self.transform,
                "q": self.q,
                "min_size": self.min_size,
                "scale": self.scale,
                "window": self.window,
                "classifier": self.classifier,
                "k": self.k,
                "purity": self.purity,
                "min_region": self.min_region,
                "levels": self.levels,
                "refine": self.refine,
                "refine_levels": self.refine_levels,
                "texture_params": self.texture_params,
            }
        )

    def __repr__(self) -> str:
        s = ", ".join(f"{k}={v!r}" for k, v in self.settings().items())
        return f"SkyClassifier({s}; {len(self.database)} learning regions)"

    # -- stages -----------------------------------------------------------

    def _prepare(self, image: Any, roi: Any) -> tuple[np.ndarray, np.ndarray | None]:
        rgb = _unit_rgb(image, -1)
        if rgb.shape[0] * rgb.shape[1] == 0:
            raise InvalidInputError("image: is empty")
        if isinstance(roi, str) and roi == "model":
            if self.roi_policy == "auto":
                roi = "auto"
            elif self.roi_policy == "mask":
                assert self.roi_mask is not None
                if self.roi_mask.shape != rgb.shape[:2]:
                    raise InvalidInputError(
                        f"image: the model's stored ROI mask is {self.roi_mask.shape}, the image "
                        f"{rgb.shape[:2]}; pass roi= explicitly for images of another size"
                    )
                roi = self.roi_mask
            else:
                roi = None
        return rgb, _roi(roi, rgb)

    def _remember_rois(self, rois: Any) -> None:
        """Record the ROI policy of :meth:`fit`: none, ``"auto"`` or one mask
        (a list of identical masks counts as one; differing per-image masks
        leave the policy at ``"none"``: pass ``roi=`` to :meth:`predict`)."""
        policy, mask = "none", None
        if isinstance(rois, str):
            policy = "auto"
        elif rois is not None:
            items = [rois] if isinstance(rois, np.ndarray) and rois.ndim == 2 else list(rois)
            if items and all(isinstance(r, str) for r in items):
                policy = "auto"
            elif items and all(r is not None and not isinstance(r, str) for r in items):
                first = np.asarray(items[0]) != 0
                if all(np.array_equal(np.asarray(r) != 0, first) for r in items[1:]):
                    policy, mask = "mask", np.ascontiguousarray(first)
        self.roi_policy, self.roi_mask = policy, mask

    def _segment(self, rgb: np.ndarray, roi: np.ndarray | None) -> np.ndarray:
        """Labels of a frame checked by :meth:`_prepare` (native front end)."""
        r = None if roi is None else np.ascontiguousarray(roi, dtype=bool)
        seg = _segment_u8(
            np.ascontiguousarray(rgb, dtype=np.uint8), r, self.invariant, self.transform, self.q, self.min_size,
            self.scale, self.window,
        )
        return seg.labels

    def _describe(self, rgb: np.ndarray, labels: np.ndarray, roi: np.ndarray | None) -> RegionDescriptors:
        if self.descriptor == "rgb":
            # The frame was checked once (_prepare) and the labels are SRM's:
            # region_descriptors' own checks would repeat that work.
            lab = np.ascontiguousarray(labels, dtype=np.uint32)
            r = None if roi is None else np.ascontiguousarray(roi, dtype=bool)
            hist, counts = _core.color_histograms(lab, rgb, self.levels, r, None, True, True)
            return RegionDescriptors(descriptor="rgb", hist=hist, counts=counts)
        return region_descriptors(
            rgb, labels, self.descriptor, roi=roi, levels=self.levels, texture_params=self.texture_params
        )

    def _bins(self, rgb: np.ndarray) -> np.ndarray:
        shift = 8 - int(np.log2(self.refine_levels))
        q = (rgb >> np.uint8(shift)).astype(np.uint32)
        s = np.uint32(8 - shift)
        out: np.ndarray = (q[..., 0] << (2 * s)) | (q[..., 1] << s) | q[..., 2]
        return out

    # -- learning ---------------------------------------------------------

    def fit(
        self, images: Iterable[Any], masks: Iterable[Any], rois: Any = None, *, append: bool = False
    ) -> SkyClassifier:
        """Build the learning database (and refinement table) from labelled images.

        Each image is segmented as in :meth:`predict`; its regions take the
        class of their mask majority inside the ROI, and regions that are
        mixed beyond ``purity`` or smaller than ``min_region`` are left out.

        Parameters
        ----------
        images : iterable of (M, N, 3) array_like
        masks : iterable of (M, N) array_like of bool
            True (or nonzero) = sky.
        rois : None, one mask, ``"auto"`` or one per image
            Also remembered as the model's :attr:`roi_policy` (saved with
            it): :meth:`predict` then uses the same rule by default.
        append : bool
            Add to the current database instead of replacing it (the ROI
            policy is kept).

        Returns
        -------
        self

        Raises
        ------
        InvalidInputError
            No image, unequal numbers of images and masks, shape mismatches.
        DatabaseError
            After learning, one class has no region (e.g. only all-sky
            images); MSRC needs both.
        """
        imgs = list(images)
        msks = list(masks)
        if not imgs:
            raise InvalidInputError("images: no image to learn from")
        if len(imgs) != len(msks):
            raise InvalidInputError(f"masks: expected {len(imgs)} masks, got {len(msks)}")
        roi_list = _roi_list(rois, len(imgs))
        self._learn((self._frame(img, m, r) for img, m, r in zip(imgs, msks, roi_list)), append=append)
        if not append:
            self._remember_rois(rois)
        return self

    def _frame(self, image: Any, mask: Any, roi: Any) -> _Frame:
        rgb, r = self._prepare(image, roi)
        truth = mask_array(mask, rgb.shape[:2], "masks")
        assert truth is not None
        labels = self._segment(rgb, r)
        d = self._describe(rgb, labels, r)
        sky, keep, _ = region_targets(labels, truth, r, purity=self.purity, min_pixels=self.min_region)
        return _Frame(rgb, r, truth, labels, d, sky, keep)

    def _learn(self, frames: Iterable[_Frame], *, append: bool = False) -> None:
        db = LearningDatabase(self.descriptor, self.descriptor_params()) if not append else self.database
        start = int(db.source.max()) + 1 if len(db) else 0
        b = self.refine_levels**3
        counts = np.zeros((2, 2, b)) if not append or self._refine_counts.shape[2] != b else self._refine_counts
        for i, f in enumerate(frames):
            db.add(f.desc.hist[f.keep], f.sky[f.keep], f.desc.counts[f.keep], start + i)
            if self.refine:
                region_sky = f.sky[f.labels]
                bins = self._bins(f.rgb)
                sel = np.ones(f.truth.shape, bool) if f.roi is None else f.roi
                for c in (0, 1):
                    s = sel & (region_sky == bool(c))
                    counts[c, 1] += np.bincount(bins[s], weights=f.truth[s], minlength=b)
                    counts[c, 0] += np.bincount(bins[s], minlength=b)
        self.database = db
        self._refine_counts = counts
        if self.refine:
            # A prior of weight 2 on the region's class: an unseen colour keeps
            # the region's class, a single contrary pixel does not flip it.
            prior = np.array([[0.0], [2.0]])
            self.refine_table = ((counts[:, 1] + prior) / (counts[:, 0] + 2.0)).astype(np.float32)
        if len(db) == 0:
            raise DatabaseError(
                f"fit: no learning region passed the filters (purity >= {self.purity} of one class inside the ROI, "
                f"at least min_region = {self.min_region} pixels); lower them, or check the masks and the "
                "segmentation (a coarse one leaves only mixed regions)"
            )
        self._check_database()

    def _check_database(self) -> None:
        db = self.database
        if len(db) == 0:
            raise DatabaseError("database: empty; fit the classifier (or load a model) first")
        if self.classifier == "msrc" and (db.n_sky == 0 or db.n_other == 0):
            raise DatabaseError(
                f"database: MSRC needs both classes, got {db.n_sky} sky and {db.n_other} non-sky regions "
                "(learn from images with and without sky)"
            )

    # -- prediction -------------------------------------------------------

    def _index(self) -> _SparseIndex:
        """The database's inverted index (:func:`_sparse_index`), cached
        until the database changes."""
        db = self.database
        c = getattr(self, "_index_cache", None)
        if c is None or c[0] is not db.hist or c[1] is not db.sky:
            c = (db.hist, db.sky, _sparse_index(db.hist, db.sky))
            self._index_cache = c
        return c[2]

    def _classify(self, hist: np.ndarray, k: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Native similarity search (:func:`_search`): no BLAS, chromaseg's pool."""
        kk = self.k if k is None else k
        return _search(hist, self._index(), kk, self.classifier)

    def predict_regions(self, image: Any, roi: Any = "model") -> RegionPrediction:
        """Segment the image and classify every region.

        Parameters
        ----------
        image : (M, N, 3) array_like
            RGB image (uint8, uint16 or float in [0, 1]).
        roi : (M, N) array_like of bool, ``"auto"``, None or ``"model"``
            Valid pixels (None: the whole image; ``"auto"``: :func:`lens_roi`).
            The default ``"model"`` applies the ROI rule the model was
            trained with (:attr:`roi_policy`); an explicit value overrides it.

        Returns
        -------
        RegionPrediction
            Regions without valid pixels are not-sky with scores (0, 0).

        Raises
        ------
        DatabaseError
            The classifier has not learned anything.
        InvalidInputError
            Bad image or ROI (including a ROI that covers no pixel, and an
            image of another size than the model's stored ROI mask).
        """
        self._check_database()
        rgb, r = self._prepare(image, roi)
        return self._predict_regions(rgb, r)

    def _predict_regions(self, rgb: np.ndarray, r: np.ndarray | None) -> RegionPrediction:
        labels = self._segment(rgb, r)
        d = self._describe(rgb, labels, r)
        self.database.check_compatible(self.descriptor, self.descriptor_params(), d.hist.shape[1])
        valid = d.counts > 0
        sky = np.zeros(d.n_regions, bool)
        scores = np.zeros((d.n_regions, 2))
        if valid.any():
            s, sc = self._classify(d.hist[valid])
            sky[valid] = s
            scores[valid] = sc
        return RegionPrediction(labels=labels, sky=sky, scores=scores, counts=d.counts, roi=r)

    def predict(self, image: Any, roi: Any = "model") -> np.ndarray:
        """The sky mask of an image: True = sky, False elsewhere and outside the ROI.

        See :meth:`predict_regions` for the arguments. With ``refine``, each
        pixel's class is then read from the refinement table at its colour
        and its region's class.
        """
        self._check_database()
        rgb, r = self._prepare(image, roi)
        pred = self._predict_regions(rgb, r)
        return self._finish(rgb, pred)

    def _finish(self, rgb: np.ndarray, pred: RegionPrediction) -> np.ndarray:
        if not self.refine or self.refine_table is None:
            return pred.mask
        t = self.refine_table
        c = getattr(self, "_refine_cache", None)
        if c is None or c[0] is not t:
            c = (t, np.ascontiguousarray((t > 0.5).ravel()))
            self._refine_cache = c
        shift = 8 - int(np.log2(self.refine_levels))
        return _pixel_classes(pred.labels, pred.sky, pred.roi, rgb, c[1], shift)

    # -- model selection --------------------------------------------------

    def cross_validate(
        self,
        images: Sequence[Any],
        masks: Sequence[Any],
        rois: Any = None,
        *,
        k_values: Iterable[int] = range(1, 11),
        folds: int = 5,
    ) -> dict[int, Any]:
        """Scores of every K by cross-validation over contiguous blocks.

        The images are split into ``folds`` contiguous blocks
        (:func:`block_folds`); for each block, a database is learned from
        the others and the block's images are classified with every K.
        Segmentations and descriptors are computed once per image.

        Returns
        -------
        dict
            K -> :class:`chromaseg.metrics.SegmentationScores` over all
            test images (mean per image, and pooled).
        """
        imgs = list(images)
        msks = list(masks)
        if len(imgs) != len(msks):
            raise InvalidInputError(f"masks: expected {len(imgs)} masks, got {len(msks)}")
        ks = [_k(k) for k in k_values]
        if not ks:
            raise InvalidInputError("k_values: no K to try")
        roi_list = _roi_list(rois, len(imgs))
        frames = [self._frame(img, m, r) for img, m, r in zip(imgs, msks, roi_list)]
        preds: dict[int, list[np.ndarray]] = {k: [] for k in ks}
        saved = (self.database, self.refine_table, self._refine_counts)
        try:
            for test in block_folds(len(imgs), folds):
                held = set(test.tolist())
                self._learn(f for i, f in enumerate(frames) if i not in held)
                self._check_database()
                for i in test:
                    f = frames[i]
                    valid = f.desc.counts > 0
                    for k in ks:
                        sky = np.zeros(f.desc.n_regions, bool)
                        if valid.any():
                            sky[valid] = self._classify(f.desc.hist[valid], k)[0]
                        rp = RegionPrediction(f.labels, sky, np.zeros((f.desc.n_regions, 2)), f.desc.counts, f.roi)
                        preds[k].append(self._finish(f.rgb, rp))
        finally:
            self.database, self.refine_table, self._refine_counts = saved
        truths = [f.truth for f in frames]
        rs = [f.roi for f in frames]
        return {k: metrics.segmentation_scores(preds[k], truths, rs) for k in ks}

    def choose_k(
        self,
        images: Sequence[Any],
        masks: Sequence[Any],
        rois: Any = None,
        *,
        k_values: Iterable[int] = range(1, 11),
        folds: int = 5,
        score: str = "mcc",
    ) -> int:
        """Set ``k`` to the best K of :meth:`cross_validate` (by mean ``score``;
        ties go to the smaller K) and return it."""
        res = self.cross_validate(images, masks, rois, k_values=k_values, folds=folds)
        if score not in ("recall", "precision", "f1", "accuracy", "mcc"):
            raise InvalidInputError(f"score: expected recall, precision, f1, accuracy or mcc, got {score!r}")
        best = max(res, key=lambda k: (getattr(res[k], score), -k))
        self.k = best
        return best

    # -- persistence ------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model: settings, database and refinement table.

        The file is a :class:`LearningDatabase` file whose header also holds
        ``kind = "model"`` and ``settings``; it loads without pickle.
        """
        self._check_database()
        header = self.database.header()
        header["kind"] = "model"
        header["settings"] = self.settings()
        header["roi_policy"] = self.roi_policy
        arrays = self.database._arrays()
        if self.refine_table is not None:
            arrays["refine_table"] = self.refine_table
        if self.roi_mask is not None:
            arrays["roi_mask"] = self.roi_mask
        _write(path, header, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SkyClassifier:
        """Read a model written by :meth:`save`.

        Raises
        ------
        DatabaseError
            Not a chromaseg model (a bare database, another format or a
            newer version), corrupt or inconsistent contents.
        """
        header, arrays = _read(path)
        if header.get("kind") != "model" or not isinstance(header.get("settings"), dict):
            raise DatabaseError(f"{os.fspath(path)}: a learning database, not a model; use LearningDatabase.load")
        try:
            clf = cls(**header["settings"])
        except (TypeError, ValueError) as e:  # InvalidInputError / InvalidDtypeError included
            raise DatabaseError(f"{os.fspath(path)}: invalid model settings ({e})") from None
        db = LearningDatabase._from(header, arrays)
        try:
            db.check_compatible(clf.descriptor, clf.descriptor_params())
        except (TypeError, ValueError) as e:
            if isinstance(e, DatabaseError):
                raise
            raise DatabaseError(f"{os.fspath(path)}: invalid model ({e})") from None
        clf.database = db
        t = arrays.get("refine_table")
        if clf.refine:
            if t is None or t.shape != (2, clf.refine_levels**3) or t.dtype != np.float32 or not np.isfinite(t).all():
                raise DatabaseError(f"{os.fspath(path)}: missing or malformed refine_table")
            clf.refine_table = t
        policy = header.get("roi_policy", "none")
        if not isinstance(policy, str) or policy not in ROI_POLICIES:
            raise DatabaseError(f"{os.fspath(path)}: roi_policy must be one of {ROI_POLICIES}, got {policy!r}")
        m = arrays.get("roi_mask")
        if (policy == "mask") != (m is not None) or (m is not None and (m.ndim != 2 or not m.any())):
            raise DatabaseError(f"{os.fspath(path)}: roi_policy {policy!r} and the roi_mask member do not agree")
        clf.roi_policy, clf.roi_mask = policy, None if m is None else np.ascontiguousarray(m, dtype=bool)
        return clf


def _roi_list(rois: Any, n: int) -> list[Any]:
    if rois is None or isinstance(rois, str) or (isinstance(rois, np.ndarray) and rois.ndim == 2):
        return [rois] * n
    out = list(rois)
    if len(out) != n:
        raise InvalidInputError(f"rois: expected None, one mask or {n} masks, got {len(out)}")
    return out
