"""Descriptor names, value ranges and texture defaults of :mod:`chromaseg.sky`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import color
from ..errors import InvalidInputError


#: Value range of every invariant's channels used to quantise its histogram
#: (chromaseg's choice: the paper quantises "the same way as RGB" without
#: giving ranges). Bounded invariants use their exact bounds; unbounded ones
#: (z-scores, log derivatives, greyworld ratios) a fixed range that holds
#: 99 % of the values of real outdoor frames; values beyond are counted in
#: the end bins. Fixed ranges keep histograms comparable across images.
INVARIANT_RANGES: dict[str, tuple[tuple[float, float], ...]] = {
    "rgb": ((0.0, 255.0),) * 3,
    "affine": ((-3.0, 3.0),) * 3,
    "greyworld": ((0.0, 3.0),) * 3,
    "rgb_rank": ((0.0, 1.0),) * 3,
    "ccci": ((-3.0, 3.0),) * 3,
    "maxrgb": ((0.0, 1.0),) * 3,
    "chromaticity": ((0.0, 1.0),) * 3,
    "comprehensive": ((0.0, 1.0),) * 3,
    "c1c2c3": ((0.0, np.pi / 2),) * 3,
    "m1m2m3": ((0.0, 1.5),) * 3,
    "l1l2l3": ((0.0, 1.0),) * 3,
    "l4l5l6": ((0.0, 0.5),) * 3,
    "c4c5c6": ((0.0, np.pi / 2),) * 3,
    "crcgcb": ((-178.755, 178.755), (-149.685, 149.685), (-225.93, 225.93)),
    "m4m5m6": ((-1.0, 1.0),) * 3,
    "a1a2a3": ((-np.pi, np.pi),) * 3,
    "l2": ((0.0, 1.0),) * 3,
    "mintensity": ((0.0, 1.0),) * 3,
    "hsl": ((0.0, 1.0),) * 3,
    "crcb": ((0.0, 255.0),) * 2,
    "o1o2": ((-180.3122, 180.3122), (-208.2066, 208.2066)),
    "redcoord": ((-3.0, 3.0),) * 3,
}

#: The 22 local colour histograms: RGB and the 21 invariants.
COLOR_DESCRIPTORS: tuple[str, ...] = ("rgb",) + tuple(color.INVARIANTS)

#: The 10 colour local texture histograms (one code image per RGB channel).
TEXTURE_DESCRIPTORS: tuple[str, ...] = (
    "lbp",
    "cs_lbp",
    "ltp",
    "iltp",
    "lqp",
    "lbp3d",
    "ldp",
    "oc_lbp",
    "lpq",
    "sdh",
)

#: The 31 hybrids: ``"rgb+<name>"`` for every invariant and texture.
HYBRID_DESCRIPTORS: tuple[str, ...] = tuple(f"rgb+{n}" for n in COLOR_DESCRIPTORS[1:] + TEXTURE_DESCRIPTORS)

#: All 63 descriptor names, in the paper's order (colour, texture, hybrid).
DESCRIPTORS: tuple[str, ...] = COLOR_DESCRIPTORS + TEXTURE_DESCRIPTORS + HYBRID_DESCRIPTORS

#: Default parameters of each texture descriptor (sheet D); override them
#: with ``texture_params``.
TEXTURE_DEFAULTS: dict[str, dict[str, Any]] = {
    "lbp": {"P": 8, "R": 1.0, "method": "default"},
    "cs_lbp": {"P": 8, "R": 1.0, "threshold": 0.0},
    "ltp": {"threshold": 5},
    "iltp": {"threshold": 5},
    "lqp": {"thresholds": (3, 10)},
    "lbp3d": {"step": 1},
    "ldp": {},
    "oc_lbp": {"P": 8, "R": 1.0},
    "lpq": {"window": 3},
    "sdh": {"levels": 32},
}

for _n in TEXTURE_DESCRIPTORS:
    assert _n in TEXTURE_DEFAULTS


@dataclass(frozen=True)
class DescriptorInfo:
    """What a descriptor name means.

    ``parts`` lists its constituents (one for colour and texture
    descriptors, ``("rgb", x)`` for a hybrid); ``kinds`` their kinds
    (``"color"`` or ``"texture"``).
    """

    name: str
    parts: tuple[str, ...]
    kinds: tuple[str, ...]

    @property
    def kind(self) -> str:
        """``"color"``, ``"texture"`` or ``"hybrid"``."""
        return "hybrid" if len(self.parts) > 1 else self.kinds[0]


def descriptor_info(name: str) -> DescriptorInfo:
    """Parse a descriptor name (case-insensitive); see :data:`DESCRIPTORS`.

    Raises
    ------
    InvalidInputError
        Unknown name; the message lists the valid ones.

    Examples
    --------
    >>> from chromaseg.sky import descriptor_info
    >>> descriptor_info("rgb+lbp").kind
    'hybrid'
    """
    if not isinstance(name, str):
        raise InvalidInputError(f"descriptor: expected a name (str), got {type(name).__name__}")
    key = name.strip().lower().replace("-", "_")
    if key not in DESCRIPTORS:
        raise InvalidInputError(f"descriptor: unknown name {name!r}; expected one of {', '.join(DESCRIPTORS)}")
    parts = tuple(key.split("+"))
    kinds = tuple("texture" if p in TEXTURE_DESCRIPTORS else "color" for p in parts)
    return DescriptorInfo(name=key, parts=parts, kinds=kinds)
