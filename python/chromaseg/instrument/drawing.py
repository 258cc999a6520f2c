"""Drawing an instrument result on its frame, :func:`overlay`."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import color_image, float_param, instance_param, int_param
from ..errors import InvalidInputError
from .result import InstrumentResult
from .stages import _unit_rgb


def overlay(image: Any, result: InstrumentResult, *, color_mask: tuple[int, int, int] = (0, 255, 0),
            alpha: float = 0.4, color_lines: tuple[int, int, int] = (255, 0, 255),
            color_axis: tuple[int, int, int] = (255, 255, 0), channel_axis: int = -1) -> np.ndarray:
    """The frame with the instrument mask blended in and the lines drawn.

    Parameters
    ----------
    image : (M, N, 3) array_like
        The frame given to :func:`segment` (any dtype it accepts).
    result : InstrumentResult
    color_mask, color_lines, color_axis : (int, int, int)
        RGB on the 8-bit scale.
    alpha : float
        Mask opacity in [0, 1].

    Returns
    -------
    (M, N, 3) ndarray of uint8
    """
    img = color_image(image, channel_axis)
    f, _ = _unit_rgb(img)
    instance_param("result", result, InstrumentResult, allow_none=False)
    alpha = float_param("alpha", alpha, 0.0, 1.0)
    color_mask, color_lines, color_axis = (_rgb_param(n, c) for n, c in (
        ("color_mask", color_mask), ("color_lines", color_lines), ("color_axis", color_axis)))
    if result.mask.shape != img.shape[:2]:
        raise InvalidInputError(f"result: mask shape {result.mask.shape} does not match the image {img.shape[:2]}")
    if not 0.0 <= alpha <= 1.0:
        raise InvalidInputError(f"alpha: expected a value in [0, 1], got {alpha!r}")
    out = f.copy()
    m = result.mask
    out[m] = (1 - alpha) * out[m] + alpha * np.asarray(color_mask, np.float32)
    out8 = np.clip(out + 0.5, 0, 255).astype(np.uint8)
    if result.lines is not None:
        for ln in result.lines.lines:
            _draw_segment(out8, ln.p0, ln.p1, color_lines)
        _draw_segment(out8, result.lines.axis.p0, result.lines.axis.p1, color_axis)
    return out8


def _rgb_param(name: str, value: Any) -> tuple[int, int, int]:
    if not isinstance(value, (tuple, list, np.ndarray)) or len(value) != 3:
        raise InvalidInputError(f"{name}: expected an (R, G, B) triple of ints 0-255, got {value!r}")
    r, g, b = (int_param(name, v, 0, 255) for v in value)
    return r, g, b


def _draw_segment(img: np.ndarray, p0: tuple[float, float], p1: tuple[float, float],
                  rgb: tuple[int, int, int], width: int = 2) -> None:
    n = int(max(abs(p1[0] - p0[0]), abs(p1[1] - p0[1]))) + 1
    rr = np.linspace(p0[0], p1[0], n)
    cc = np.linspace(p0[1], p1[1], n)
    for dr in range(-(width // 2), width - width // 2):
        for dc in range(-(width // 2), width - width // 2):
            r = np.clip(np.round(rr).astype(int) + dr, 0, img.shape[0] - 1)
            c = np.clip(np.round(cc).astype(int) + dc, 0, img.shape[1] - 1)
            img[r, c] = rgb
