"""purity_display on every one of the 2^24 uint8 colours, against exact
integer arithmetic (C' = N / D rounded half up, clipped to 0..255)."""

from __future__ import annotations

import numpy as np

from chromaseg import color


def test_every_uint8_colour_rounds_exactly() -> None:
    v = np.arange(1 << 24, dtype=np.int64)
    c = np.stack([(v >> 16) & 255, (v >> 8) & 255, v & 255], axis=-1)
    out = color.purity_display(c.astype(np.uint8).reshape(4096, 4096, 3)).reshape(-1, 3).astype(np.int64)
    s, mn, mx = c.sum(1), c.min(1), c.max(1)
    chromatic = mx != mn
    span = s - 3 * mn
    d = 3 * mx * span
    ref = c.copy()
    for ch in range(3):
        n = s * mx * span + (mx - mn) * s * (3 * c[:, ch] - s)
        q = np.floor_divide(2 * n[chromatic] + d[chromatic], 2 * d[chromatic])
        ref[chromatic, ch] = np.clip(q, 0, 255)
    bad = np.flatnonzero((out != ref).any(axis=1))
    assert bad.size == 0, f"{bad.size} colours differ, first {c[bad[:5]].tolist()}"
