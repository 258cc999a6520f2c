"""The per-pixel stages of the instrument pipeline: deinterlacing, the
grey-ness feature and its masks, the field of view and the border ratio ρ."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .. import _core
from ..regions import _connectivity
from . import _kernels as K
from .._validate import as_array, choice_param, color_image, float_param, label_image, mask_array
from ..errors import InvalidDtypeError, InvalidInputError
from .params import Feature


def deinterlace(image: Any, field: Literal["even", "odd"] = "even") -> np.ndarray:
    """Keep one field of an interlaced frame and line-double it back.

    Rows of the other field are replaced by the mean of the field rows
    above and below (the last row repeats its neighbour), so moving objects
    lose their comb artefacts and the frame keeps its size.

    Parameters
    ----------
    image : (M, N) or (M, N, C) array_like
    field : {"even", "odd"}
        Rows 0, 2, 4, ... ("even") or 1, 3, 5, ... ("odd") are kept.

    Returns
    -------
    ndarray
        Same shape and dtype as the input.

    Examples
    --------
    >>> deinterlace(np.array([[0], [9], [4], [9]], dtype=np.uint8))[:, 0]
    array([0, 2, 4, 4], dtype=uint8)
    """
    a = as_array(image, "image")
    if a.ndim not in (2, 3) or a.shape[0] < 2:
        raise InvalidInputError(f"image: expected (M, N) or (M, N, C) with M >= 2, got shape {a.shape}")
    if a.dtype == np.bool_ or a.dtype.kind not in "uif":
        raise InvalidDtypeError(f"image: expected an integer or float dtype, got {a.dtype}")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise InvalidInputError("image: contains NaN or infinite values")
    choice_param("field", field, ("even", "odd"))
    return _deinterlace(a, field)


def _deinterlace(a: np.ndarray, field: str) -> np.ndarray:
    """:func:`deinterlace` of a checked (M, N[, C]) array, M >= 2."""
    start = 0 if field == "even" else 1
    out = a.copy()
    kept = a[start::2].astype(np.float64)
    # rows of the other field: mean of the kept rows around them
    other = np.arange(1 - start, a.shape[0], 2)
    above = (other - 1 - start) // 2
    below = above + 1
    above = np.clip(above, 0, kept.shape[0] - 1)
    below = np.clip(below, 0, kept.shape[0] - 1)
    vals = 0.5 * (kept[above] + kept[below])
    if a.dtype.kind in "ui":
        vals = np.floor(vals + 0.5)
    out[other] = vals.astype(a.dtype)
    return out


def _unit_rgb(img: np.ndarray) -> tuple[np.ndarray, float]:
    """RGB as float32 on the 8-bit scale, and the full scale of the input."""
    if img.dtype == np.uint8:
        return img.astype(np.float32), 255.0
    if img.dtype == np.uint16:
        return img.astype(np.float32) * np.float32(255.0 / 65535.0), 65535.0
    return img.astype(np.float32) * np.float32(255.0), 1.0


@dataclass(frozen=True)
class GreyMaps:
    """Output of :func:`grey_maps`.

    Attributes
    ----------
    feature : (M, N) ndarray of uint8
        Grey-ness, low = grey.
    high : (M, N) ndarray of bool
        High-intensity pixels.
    dark : (M, N) ndarray of bool
        Dark pixels (all False without a dark rule).
    direction : (float, float)
        Unit chroma direction used by ``"scene_chroma"`` ((1, 0) for purity).
    """

    feature: np.ndarray
    high: np.ndarray
    dark: np.ndarray
    direction: tuple[float, float]

    @property
    def meaningless(self) -> np.ndarray:
        """High-intensity or dark: pixels whose feature means nothing."""
        return self.high | self.dark


def grey_maps(
    image: Any,
    feature: Feature = "purity",
    *,
    high_intensity: float = 0.9,
    dark_level: float | None = None,
    direction: tuple[float, float] | None = None,
    channel_axis: int = -1,
) -> GreyMaps:
    """The 8-bit grey-ness image that the pipeline thresholds, and the
    masks of the pixels where it means nothing, in one pass.

    ``feature="purity"``
        S' = 1 − min(R, G, B) / max(R, G, B) (the paper's eq. 2) on the
        8-bit scale, rounded half up (exactly, in integers, for uint8).
        Black gives 0.
    ``feature="scene_chroma"``
        chromaseg's definition. The chroma vector of the hexcone plane,
        c = (R − (G + B)/2, √3/2 (G − B)) on the 8-bit scale, projected on
        the unit direction u of the scene's mean chroma (over the pixels
        that are neither high-intensity nor dark; red when that mean is
        shorter than 1, or ``direction`` when given), clipped to [0, 128]
        and scaled to 0–255. It measures how much of the scene's own colour
        a pixel has in absolute terms, so dark grey and black shafts are
        low, where their purity is noise (a ratio of two small numbers).
        Measured on the EndoVis frames, it is the better feature (see
        ``docs/evaluation.md``).

    High intensity: HSI intensity (R + G + B)/3 strictly above
    ``high_intensity`` of full scale (the paper's rule, as
    :func:`chromaseg.color.high_intensity_mask`). Dark: max(R, G, B) strictly
    below ``dark_level`` of full scale (chromaseg's addition; None: off).

    Parameters
    ----------
    image : (M, N, 3) array_like
        RGB, uint8, uint16 or float in [0, 1].
    feature : {"purity", "scene_chroma"}
    high_intensity : float, optional
    dark_level : float or None, optional
    direction : (float, float), optional
        Fixed chroma direction for ``"scene_chroma"`` (normalised here).
    channel_axis : int, optional

    Returns
    -------
    GreyMaps

    Examples
    --------
    >>> img = np.array([[[200, 100, 100], [90, 90, 90], [255, 250, 250]]], dtype=np.uint8)
    >>> m = grey_maps(img)
    >>> m.feature, m.high
    (array([[128,   0,   5]], dtype=uint8), array([[False, False,  True]]))
    >>> grey_maps(img, "scene_chroma").feature
    array([[199,   0,  10]], dtype=uint8)
    """
    img = color_image(image, channel_axis)
    choice_param("feature", feature, ("purity", "scene_chroma"))
    high_intensity = float_param("high_intensity", high_intensity, 0.0, 1.0)
    if dark_level is not None:
        dark_level = float_param("dark_level", dark_level, 0.0, 1.0)
    d = None
    if direction is not None:
        if not isinstance(direction, (tuple, list, np.ndarray)) or len(direction) != 2:
            raise InvalidInputError(f"direction: expected a (u1, u2) pair, got {direction!r}")
        d = (float_param("direction[0]", direction[0], -1e6, 1e6), float_param("direction[1]", direction[1], -1e6, 1e6))
    return _grey_maps(img, feature, float(high_intensity), None if dark_level is None else float(dark_level), d)


def _grey_maps(img: np.ndarray, feature: str, high_intensity: float, dark_level: float | None,
               direction: tuple[float, float] | None = None) -> GreyMaps:
    """:func:`grey_maps` of a frame already checked by ``color_image``."""
    f, hi, dk, u = _core.grey_maps(img, feature, high_intensity, dark_level, direction)
    return GreyMaps(f, hi, dk, (float(u[0]), float(u[1])))


def grey_feature(image: Any, feature: Feature = "purity", *, channel_axis: int = -1) -> np.ndarray:
    """The 8-bit grey-ness image alone (:func:`grey_maps` with the default
    masks).

    Examples
    --------
    >>> grey_feature(np.array([[[3, 6, 3], [3, 4, 5]]], dtype=np.uint8))
    array([[128, 102]], dtype=uint8)
    """
    return grey_maps(image, feature, channel_axis=channel_axis).feature


def meaningless_mask(
    image: Any,
    high_intensity: float = 0.9,
    dark_level: float | None = None,
    *,
    channel_axis: int = -1,
) -> np.ndarray:
    """Pixels whose grey-ness means nothing: too bright, or too dark.

    Returns
    -------
    (M, N) ndarray of bool

    Examples
    --------
    >>> img = np.array([[[250, 250, 250], [5, 3, 2], [120, 60, 60]]], dtype=np.uint8)
    >>> meaningless_mask(img, dark_level=0.05)
    array([[ True,  True, False]])
    """
    return grey_maps(image, high_intensity=high_intensity, dark_level=dark_level,
                     channel_axis=channel_axis).meaningless


def field_of_view(dark: Any, *, connectivity: int = 4) -> np.ndarray:
    """The view of the optic: everything but the dark surround.

    The surround is the union of the dark components that touch the image
    border (a circular optic's black corners, letterbox bars). Dark pixels
    inside the view (a black shaft that does not touch the border, shadows)
    stay in the view.

    Parameters
    ----------
    dark : (M, N) array_like of bool
        Dark pixels, e.g. ``max(R, G, B) < 5 %`` of full scale.
    connectivity : {4, 8}

    Returns
    -------
    (M, N) ndarray of bool
        True inside the view.

    Examples
    --------
    >>> d = np.zeros((4, 5), bool); d[:, 0] = True; d[2, 2] = True
    >>> field_of_view(d).astype(int)
    array([[0, 1, 1, 1, 1],
           [0, 1, 1, 1, 1],
           [0, 1, 1, 1, 1],
           [0, 1, 1, 1, 1]])
    """
    raw = as_array(dark, "dark")
    if raw.ndim != 2:
        raise InvalidInputError(f"dark: expected an (M, N) mask, got shape {raw.shape}")
    d = mask_array(raw, raw.shape, "dark")
    assert d is not None
    return _field_of_view(d, _connectivity(connectivity))


def _field_of_view(d: np.ndarray, connectivity: int = 4) -> np.ndarray:
    """:func:`field_of_view` of a C-contiguous bool mask."""
    labels, n = K.label(d, connectivity)
    edge = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
    touching = np.unique(edge[edge > 0])
    if touching.size == 0:
        return np.ones(d.shape, dtype=bool)
    lut = np.zeros(n + 1, dtype=bool)
    lut[touching] = True
    return ~lut[labels]


def border_ratios(labels: Any, outside: Any = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's ratio ρ for every region of a label image.

    ρ = (contour sides on the border) / (all contour sides), counting
    4-neighbour pixel sides between a region and anything else. The border
    is the image edge and, when ``outside`` is given, every side shared
    with an outside pixel (the optic's dark surround). Region 0 is the
    background and gets ρ = 0.

    Parameters
    ----------
    labels : (M, N) array_like of int
        0 = background, 1..n regions.
    outside : (M, N) array_like of bool, optional
        Pixels outside the view; they belong to no region.

    Returns
    -------
    rho, border, perimeter : (n + 1,) ndarrays
        float64 ratio and the int64 side counts.

    Examples
    --------
    >>> lab = np.array([[1, 1, 0], [1, 1, 0], [0, 0, 0]])
    >>> border_ratios(lab)[0]
    array([0. , 0.5])
    """
    lab, n = label_image(labels)
    n -= 1
    m = mask_array(outside, lab.shape, "outside")
    out = np.zeros(lab.shape, bool) if m is None else m
    rho, border, perimeter, _ = _border_stats(lab, out, n)
    return rho, border, perimeter


def _border_stats(lab: np.ndarray, out: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """ρ, border sides, perimeter and area of regions 0..n in one region
    graph pass: the outside pixels become region n + 1, and their shared
    boundary with a region counts as border."""
    if out.any():
        lab = np.where(out, n + 1, lab).astype(np.uint32)
        g = K.region_graph(lab, n + 2)
        perimeter = np.asarray(g["perimeter"], dtype=np.int64)[: n + 1].copy()
        border = np.asarray(g["border_length"], dtype=np.int64)[: n + 1].copy()
        e = np.asarray(g["edges"])
        length = np.asarray(g["edge_length"], dtype=np.int64)
        sel = e[:, 1] == n + 1
        np.add.at(border, e[sel, 0], length[sel])
    else:
        g = K.region_graph(np.ascontiguousarray(lab, dtype=np.uint32), n + 1)
        perimeter = np.asarray(g["perimeter"], dtype=np.int64).copy()
        border = np.asarray(g["border_length"], dtype=np.int64).copy()
    area = np.asarray(g["area"], dtype=np.int64)[: n + 1]
    rho = np.zeros(n + 1)
    nz = perimeter > 0
    rho[nz] = border[nz] / perimeter[nz]
    rho[0] = 0.0
    return rho, border, perimeter, area
