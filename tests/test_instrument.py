"""The grey-region instrument pipeline: stages against numpy references,
the assembled pipeline on synthetic frames, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

import chromaseg
from chromaseg import InvalidDtypeError, InvalidInputError, instrument
from chromaseg.color import high_intensity_mask
from chromaseg.instrument import (
    DEFAULT,
    PAPER,
    border_ratios,
    deinterlace,
    field_of_view,
    grey_maps,
    segment,
)


def _purity_u8_reference(img: np.ndarray) -> np.ndarray:
    """255 (max - min) / max rounded half up, exactly (integers)."""
    f = img.astype(np.int64)
    mx = f.max(axis=2)
    mn = f.min(axis=2)
    out = np.zeros(mx.shape, np.int64)
    nz = mx > 0
    out[nz] = (510 * (mx[nz] - mn[nz]) + mx[nz]) // (2 * mx[nz])
    return out.astype(np.uint8)


def _scene_chroma_reference(img: np.ndarray, valid: np.ndarray, scale: float) -> tuple[np.ndarray, tuple[float, float]]:
    f = img.astype(np.float64) * (255.0 / scale)
    c1 = f[..., 0] - 0.5 * (f[..., 1] + f[..., 2])
    c2 = math.sqrt(3) / 2 * (f[..., 1] - f[..., 2])
    m = np.array([c1[valid].mean(), c2[valid].mean()]) if valid.any() else np.zeros(2)
    n = np.hypot(*m)
    u = m / n if n >= 1 else np.array([1.0, 0.0])
    v = np.clip((c1 * u[0] + c2 * u[1]) * 255 / 128, 0, 255)
    return np.floor(v + 0.5).astype(np.uint8), (float(u[0]), float(u[1]))


def test_purity_feature_is_exact(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (37, 53, 3)).astype(np.uint8)
    img[0, :5] = 0
    np.testing.assert_array_equal(grey_maps(img).feature, _purity_u8_reference(img))


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64])
def test_scene_chroma_matches_reference(rng: np.random.Generator, dtype: type) -> None:
    base = rng.integers(0, 256, (29, 41, 3))
    base[..., 0] = np.maximum(base[..., 0], 120)  # a reddish scene
    if dtype == np.uint8:
        img, scale = base.astype(np.uint8), 255.0
    elif dtype == np.uint16:
        img, scale = (base * 257).astype(np.uint16), 65535.0
    else:
        img, scale = (base / 255.0).astype(dtype), 1.0
    m = grey_maps(img, "scene_chroma", dark_level=0.05)
    f = base.astype(np.float64)
    valid = ~((f.sum(axis=2) > np.floor(3 * 0.9 * 255)) | (f.max(axis=2) < 0.05 * 255))
    want, u = _scene_chroma_reference(img, valid, scale)
    assert m.direction == pytest.approx(u, abs=1e-9)
    diff = np.abs(m.feature.astype(int) - want.astype(int))
    assert diff.max() <= 1
    assert (diff > 0).mean() < 0.01


def test_masks_match_the_colour_kernels(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (40, 40, 3)).astype(np.uint8)
    img[:5] = 250
    img[-5:] = 3
    m = grey_maps(img, dark_level=0.05)
    np.testing.assert_array_equal(m.high, high_intensity_mask(img, 0.9))
    np.testing.assert_array_equal(m.dark, img.max(axis=2) < 0.05 * 255)
    assert not grey_maps(img).dark.any()


def test_fixed_direction_and_bad_parameters() -> None:
    img = np.array([[[100, 150, 100], [100, 100, 150]]], dtype=np.uint8)
    g = grey_maps(img, "scene_chroma", direction=(0, 10))
    assert g.direction == pytest.approx((0.0, 1.0))
    assert g.feature[0, 0] > 0 and g.feature[0, 1] == 0
    with pytest.raises(InvalidInputError, match="direction"):
        grey_maps(img, "scene_chroma", direction=(0, 0))
    with pytest.raises(InvalidInputError, match="high_intensity"):
        grey_maps(img, high_intensity=2.0)
    with pytest.raises(InvalidInputError, match="feature"):
        grey_maps(img, "hue")  # type: ignore[arg-type]
    with pytest.raises(InvalidDtypeError):
        grey_maps(img.astype(np.int8))


def test_deinterlace_reference(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, (9, 6, 3)).astype(np.uint8)
    for field, start in (("even", 0), ("odd", 1)):
        out = deinterlace(img, field)
        np.testing.assert_array_equal(out[start::2], img[start::2])
        f = img.astype(float)
        for r in range(1 - start, 9, 2):
            above = r - 1 if r - 1 >= 0 else r + 1
            below = r + 1 if r + 1 < 9 else r - 1
            np.testing.assert_array_equal(out[r], np.floor(0.5 * (f[above] + f[below]) + 0.5).astype(np.uint8))
    with pytest.raises(InvalidInputError):
        deinterlace(img, "both")  # type: ignore[arg-type]


def _rho_reference(labels: np.ndarray, outside: np.ndarray) -> np.ndarray:
    n = int(labels.max())
    per = np.zeros(n + 1)
    bor = np.zeros(n + 1)
    h, w = labels.shape
    for y in range(h):
        for x in range(w):
            lab = labels[y, x]
            if lab == 0:
                continue
            for dy, dx in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                yy, xx = y + dy, x + dx
                if not (0 <= yy < h and 0 <= xx < w):
                    per[lab] += 1
                    bor[lab] += 1
                elif labels[yy, xx] != lab:
                    per[lab] += 1
                    bor[lab] += bool(outside[yy, xx])
    rho = np.zeros(n + 1)
    rho[1:] = bor[1:] / np.maximum(per[1:], 1)
    return rho


def test_border_ratios_against_a_loop(rng: np.random.Generator) -> None:
    labels = rng.integers(0, 5, (23, 31)).astype(np.uint32)
    outside = rng.random((23, 31)) < 0.1
    labels[outside] = 0
    rho, border, per = border_ratios(labels, outside)
    np.testing.assert_allclose(rho, _rho_reference(labels, outside))
    rho0, _, _ = border_ratios(labels)
    np.testing.assert_allclose(rho0, _rho_reference(labels, np.zeros_like(outside)))


def _scene(h: int = 240, w: int = 320, seed: int = 0, bars: tuple[tuple[int, int, int], ...] = ((100, 140, 200),),
           slope: float = 0.15) -> tuple[np.ndarray, np.ndarray]:
    """Red tissue with grey shafts entering from the left: (row0, row1, length)."""
    rng = np.random.default_rng(seed)
    img = np.empty((h, w, 3), np.float64)
    img[:] = (175, 70, 60)
    yy, xx = np.mgrid[0:h, 0:w]
    img += 25 * np.sin(xx / 23.0)[..., None] * np.array([1, 0.4, 0.3])  # shading
    truth = np.zeros((h, w), bool)
    for r0, r1, length in bars:
        centre = 0.5 * (r0 + r1) + slope * xx
        half = 0.5 * (r1 - r0)
        bar = (np.abs(yy - centre) <= half) & (xx < length)
        img[bar] = (115, 115, 118)
        truth |= bar
    img += rng.normal(0, 3, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8), truth


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


@pytest.mark.parametrize("params", [DEFAULT, PAPER], ids=["default", "paper"])
def test_segment_finds_a_grey_shaft(params: instrument.InstrumentParams) -> None:
    img, truth = _scene()
    r = segment(img, params)
    assert r.found and r.reason is None
    assert _iou(r.mask, truth) > 0.9
    assert r.mask.dtype == np.bool_ and r.mask.shape == truth.shape
    assert r.labels.dtype == np.uint32
    assert r.thresholds and len(r.etas) == len(r.thresholds)
    assert all(0 < e <= 1 for e in r.etas)
    assert r.candidates[0].label == 1 and r.candidates[0].border_ratio < 0.35
    assert list(r.timings)[0].startswith("high-intensity")
    assert all(v >= 0 for v in r.timings.values())
    with pytest.raises(Exception):
        r.mask = None  # type: ignore[misc]  # frozen


def test_line_pair_on_the_synthetic_shaft() -> None:
    img, truth = _scene(slope=0.15)
    r = segment(img, edge_source="mask")
    assert r.lines is not None
    want = math.atan(0.15)  # row = c + 0.15 col: direction (0.15, 1) in (row, col)
    for ln in r.lines.lines:
        d = ln.direction
        ang = math.degrees(abs(math.atan2(d[0], d[1]) % math.pi - want % math.pi))
        assert min(ang, 180 - ang) < 1.0
        assert ln.length > 150
    # the two lines are the bar's two edges, 40 px apart across the bar
    a, b = r.lines.lines
    mid = np.mean([a.p0, a.p1, b.p0, b.p1], axis=0)
    da = mid[1] * math.cos(a.theta) + mid[0] * math.sin(a.theta) - a.rho
    db = mid[1] * math.cos(b.theta) + mid[0] * math.sin(b.theta) - b.rho
    # perpendicular separation of the two edges: the bar is 40 px tall, i.e.
    # 40 cos(atan 0.15) = 39.6 px across (signed distances, normals may differ)
    sep = abs(da) + abs(db) if da * db < 0 else abs(da - db)
    assert 37 < sep < 42
    assert 0 < r.lines.confidence <= 1
    axis = r.lines.axis
    assert abs(axis.theta - 0.5 * (a.theta + b.theta)) < 0.02


def test_several_instruments_are_ranked() -> None:
    img, truth = _scene(bars=((40, 70, 180), (160, 195, 230)), slope=0.05)
    r = segment(img)
    assert len(r.candidates) >= 2
    assert [c.label for c in r.candidates] == list(range(1, len(r.candidates) + 1))
    ratios = [c.border_ratio for c in r.candidates]
    assert ratios == sorted(ratios)
    assert _iou(r.mask, truth) > 0.85
    single = segment(img, select="lowest")
    assert len(single.candidates) == 1


def test_fit_line_pair_on_synthetic_points() -> None:
    cols = np.arange(20, 300)
    pts = np.concatenate([np.stack([0.2 * cols + 50, cols], 1), np.stack([0.2 * cols + 90, cols], 1)])
    region = np.zeros((240, 320), bool)
    yy, xx = np.mgrid[0:240, 0:320]
    region[(yy >= 0.2 * xx + 50) & (yy <= 0.2 * xx + 90)] = True
    pair = instrument.fit_line_pair(pts, (240, 320), region=region)
    assert pair is not None
    for ln in pair.lines:
        assert ln.n_inliers >= 250
        assert ln.rms < 0.6
    offsets = sorted(ln.p0[0] - 0.2 * ln.p0[1] for ln in pair.lines)
    assert offsets == pytest.approx([50, 90], abs=1.0)
    assert instrument.fit_line_pair(pts[:3], (240, 320)) is None
    # one line only: no pair
    assert instrument.fit_line_pair(pts[: len(cols)], (240, 320)) is None


@pytest.mark.parametrize(
    "frame, reason",
    [
        (np.full((64, 80, 3), (170, 60, 50), np.uint8), "single mode|no grey"),
        (np.zeros((64, 80, 3), np.uint8), "no meaningful"),
        (np.full((64, 80, 3), 255, np.uint8), "no meaningful"),
        (np.full((64, 80, 3), 120, np.uint8), "single mode|no grey"),
    ],
    ids=["red", "black", "saturated", "all-grey"],
)
def test_empty_frames_have_a_reason(frame: np.ndarray, reason: str) -> None:
    import re

    r = segment(frame)
    assert not r.found
    assert r.reason is not None and re.search(reason, r.reason)
    assert r.mask.shape == frame.shape[:2] and not r.mask.any()
    assert r.lines is None


def test_bad_input() -> None:
    img, _ = _scene(64, 80)
    with pytest.raises(InvalidInputError, match="8x8"):
        segment(img[:7, :7])
    with pytest.raises(InvalidInputError):
        segment(img[..., :2])
    with pytest.raises(InvalidDtypeError):
        segment(img.astype(np.int16))
    with pytest.raises(InvalidInputError, match="unknown"):
        segment(img, not_a_parameter=1)
    with pytest.raises(InvalidInputError, match="connectivity"):
        segment(img, connectivity=6)
    with pytest.raises(InvalidInputError, match="roi"):
        segment(img, roi=(0, 0, 100, 100))
    r = segment(img)
    with pytest.raises(InvalidInputError, match="shape"):
        instrument.overlay(img[:32], r)


@pytest.mark.parametrize("dtype", [np.uint16, np.float32, np.float64])
def test_other_dtypes_give_the_same_mask(dtype: type) -> None:
    img, truth = _scene()
    ref = segment(img).mask
    conv = (img.astype(np.uint16) * 257) if dtype == np.uint16 else (img / 255.0).astype(dtype)
    assert _iou(segment(conv).mask, ref) > 0.98


def test_channel_axis_and_deinterlace() -> None:
    img, truth = _scene()
    ref = segment(img).mask
    np.testing.assert_array_equal(segment(np.moveaxis(img, -1, 0), channel_axis=0).mask, ref)
    assert _iou(segment(img, deinterlace="even").mask, truth) > 0.85


def test_overlay_draws_mask_and_lines() -> None:
    img, truth = _scene()
    r = segment(img, edge_source="mask")
    out = instrument.overlay(img, r)
    assert out.shape == img.shape and out.dtype == np.uint8
    changed = np.any(out != img, axis=2)
    assert changed[r.mask].mean() > 0.95
    assert (out == np.array([255, 0, 255], np.uint8)).all(axis=2).sum() > 100


def test_tracker_reuses_thresholds_and_recovers() -> None:
    tracker = instrument.InstrumentTracker(refresh=0)
    ious = []
    for k in range(6):
        img, truth = _scene(seed=k, bars=((100 + 2 * k, 140 + 2 * k, 200),))
        r = tracker.update(img)
        ious.append(_iou(r.mask, truth))
    assert tracker.n_full >= 1 and tracker.n_tracked >= 4
    assert min(ious) > 0.85
    # a frame without an instrument loses the track, then the full pipeline runs
    red = np.full((240, 320, 3), (170, 60, 50), np.uint8)
    r = tracker.update(red)
    assert not r.found
    n_full = tracker.n_full
    img, truth = _scene(seed=9)
    assert _iou(tracker.update(img).mask, truth) > 0.85
    assert tracker.n_full == n_full + 1
    with pytest.raises(InvalidInputError):
        instrument.InstrumentTracker(margin=2.0)


def test_field_of_view_excludes_a_black_surround() -> None:
    img, truth = _scene()
    yy, xx = np.mgrid[0:240, 0:320]
    outside = (yy - 120) ** 2 + (xx - 160) ** 2 > 150**2
    img[outside] = 0
    truth &= ~outside
    r = segment(img)
    assert not (r.mask & outside).any()
    assert _iou(r.mask, truth) > 0.8
    dark = grey_maps(img, dark_level=0.05).dark
    view = field_of_view(dark)
    np.testing.assert_array_equal(view, ~outside | ~dark)


def test_cli_instrument(tmp_path: "Path") -> None:  # noqa: F821
    import json

    from chromaseg import cli, io

    img, _ = _scene()
    src = tmp_path / "frame.png"
    io.imwrite(src, img)
    out = tmp_path / "out"
    assert cli.main(["instrument", str(src), "--output", str(out), "--set", "grow_scale=1"]) == 0
    rows = json.loads((out / "results.json").read_text())
    assert rows[0]["found"] is True and rows[0]["area"] > 5000
    assert io.imread(out / "frame_mask.png", mode="gray").max() == 255
    assert cli.main(["instrument", str(src), "--output", str(out), "--set", "connectivity=5"]) == 2


@pytest.mark.parametrize("k", [1, 2, 3, 5])
def test_block_reductions_match_numpy(rng: np.random.Generator, k: int) -> None:
    from chromaseg import _core

    img = rng.integers(0, 256, (37, 43, 3)).astype(np.uint8)
    h, w = 37 // k, 43 // k
    blocks = img[: h * k, : w * k].astype(np.float64).reshape(h, k, w, k, 3).mean(axis=(1, 3))
    r, g, b = blocks[..., 0], blocks[..., 1], blocks[..., 2]
    want = np.stack([(r + g + b) / 6, r - 0.5 * (g + b), math.sqrt(3) / 2 * (g - b)], axis=-1) / 512 + 0.5
    np.testing.assert_allclose(_core.opponent_blocks(img, k), want, atol=1e-6)
    np.testing.assert_allclose(_core.opponent_blocks((img / 255.0).astype(np.float32), k), want, atol=1e-5)
    m = rng.random((37, 43)) < 0.4
    counts = m[: h * k, : w * k].reshape(h, k, w, k).sum(axis=(1, 3))
    np.testing.assert_array_equal(_core.block_counts(m, k), counts)
    with pytest.raises(InvalidInputError):
        _core.block_counts(m, 0)
    with pytest.raises(InvalidInputError):
        _core.block_counts(m, 50)


def test_given_thresholds_and_roi() -> None:
    img, truth = _scene()
    full = segment(img)
    again = segment(img, thresholds=full.thresholds)
    np.testing.assert_array_equal(again.mask, full.mask)
    assert again.etas == tuple(0.0 for _ in full.thresholds)
    part = segment(img, roi=(60, 0, 200, 260), thresholds=full.thresholds)
    assert part.mask.shape == img.shape[:2]
    assert not part.mask[:60].any() and not part.mask[200:].any()
    assert _iou(part.mask, truth) > 0.85
    assert part.lines is not None  # and in frame coordinates
    assert all(60 <= ln.p0[0] <= 200 and 60 <= ln.p1[0] <= 200 for ln in part.lines.lines)
    assert _iou(part.mask, full.mask) > 0.95
    with pytest.raises(InvalidInputError, match="thresholds"):
        segment(img, thresholds=(300,))
    with pytest.raises(InvalidInputError, match="thresholds"):
        segment(img, thresholds=("a",))  # type: ignore[arg-type]
