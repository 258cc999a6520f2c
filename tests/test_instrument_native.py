"""The native stages of the instrument pipeline (issue 16) against
independent transcriptions.

* The growing stage (``_core.instrument_grow``) against its steps written
  in numpy / scipy with the slow seeded-region-growing oracle of
  ``tests/reference_grow.py``.
* The line stage (``_core.instrument_line_pairs``, ``instrument_longest_run``)
  against the analytic geometry of synthetic edge points, and against the
  Python implementation that :func:`chromaseg.instrument.fit_line_pair` keeps
  (the same rules written in numpy; a consistency check of the two code
  paths, the geometry being the independent reference).
* Bad arguments of the native entry points give chromaseg's errors.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage as ndi

from chromaseg import InvalidInputError, _core
from chromaseg.instrument import DEFAULT, fit_line_pair
from chromaseg.instrument.lines import _fit_line_pair

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reference_grow import srg_slow  # noqa: E402

# ------------------------------------------------------------ growing stage


def _grow_reference(small: np.ndarray, feat: np.ndarray, cores: np.ndarray, view: np.ndarray, k: int,
                    connectivity: int, queue: str, bg_t: int | None, fill_max: int | None) -> np.ndarray:
    """The growing stage's documented steps, in numpy / scipy."""
    h, w = cores.shape
    hb, wb = h // k, w // k
    n = int(cores.max())

    def blocks(m: np.ndarray) -> np.ndarray:
        return m[: hb * k, : wb * k].reshape(hb, k, wb, k).sum(axis=(1, 3))

    out = cores.astype(np.int64)
    if small is not None:
        src = ((feat > bg_t) if bg_t is not None else (cores == 0)) & view
        bg = blocks(src) == k * k
        full = blocks(cores > 0) == k * k
        outside = blocks(~view) >= math.ceil(0.5 * k * k - 1e-9)
        bgl, _ = ndi.label(bg, np.ones((3, 3)) if connectivity == 8 else None)
        seeds = np.zeros((hb, wb), np.int64)
        seeds[bg] = bgl[bg] + n
        corner = cores[: hb * k: k, : wb * k: k]
        seeds[full] = corner[full]
        grown = np.asarray(srg_slow(small, seeds, ~outside, connectivity, "nearest", queue))
        grown = np.where(grown <= n, grown, 0)
        rows = np.minimum(np.arange(h) // k, hb - 1)
        cols = np.minimum(np.arange(w) // k, wb - 1)
        out = grown[rows][:, cols]
        if k > 1:
            out = np.where(cores > 0, cores, out)
        out = np.where(view, out, 0)
    if fill_max is not None:
        lab, _ = ndi.label(out == 0)  # 4-connected background components
        sizes = np.bincount(lab.ravel())
        holes = (lab > 0) & (sizes[lab] <= fill_max) & view
        top = int(out.max())
        res = out.copy()
        for r in range(h):
            last = 0
            for c in range(w):
                if out[r, c] > 0:
                    last = int(out[r, c])
                elif holes[r, c]:
                    res[r, c] = 1 if top == 1 else (last if last > 0 else top)
        out = res
    return out.astype(np.uint32)


def _grow_scene(seed: int, h: int = 18, w: int = 22) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    cores = np.zeros((h, w), np.uint32)
    cores[2:7, 0:9] = 1
    cores[11:16, 12:w] = 2
    cores[4, 3] = 0  # a hole in core 1
    feat = rng.integers(120, 256, (h, w)).astype(np.uint8)
    feat[cores > 0] = rng.integers(0, 30, int((cores > 0).sum()))
    feat[7:11, :] = rng.integers(30, 100, (4, w))  # an undecided band
    view = np.ones((h, w), bool)
    view[:4, -5:] = False  # a dark corner
    return cores, feat, view


@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("queue", ["heap", "bucket"])
@pytest.mark.parametrize("seed", [0, 1])
def test_grow_stage_matches_its_steps(k: int, queue: str, seed: int) -> None:
    cores, feat, view = _grow_scene(seed)
    rng = np.random.default_rng(100 + seed)
    small = rng.random((cores.shape[0] // k, cores.shape[1] // k, 3)).astype(np.float32)
    for bg_t, fill_max in ((100, None), (None, 4), (60, 40)):
        got = _core.instrument_grow(small, feat, cores, view, k, 8, queue, bg_t, fill_max)
        want = _grow_reference(small, feat, cores, view, k, 8, queue, bg_t, fill_max)
        np.testing.assert_array_equal(got, want, err_msg=f"k={k} bg_t={bg_t} fill_max={fill_max}")


def test_grow_stage_fill_only_and_four_connectivity() -> None:
    cores, feat, view = _grow_scene(3)
    got = _core.instrument_grow(None, feat, cores, view, 2, 4, "heap", None, 3)
    np.testing.assert_array_equal(got, _grow_reference(None, feat, cores, view, 2, 4, "heap", None, 3))  # type: ignore[arg-type]
    assert got[4, 3] == 1  # the one-pixel hole of core 1 takes its label
    small = np.random.default_rng(5).integers(0, 256, (18, 22, 1)).astype(np.uint8)
    got = _core.instrument_grow(small, feat, cores, view, 1, 4, "bucket", 100, None)
    np.testing.assert_array_equal(got, _grow_reference(small, feat, cores, view, 1, 4, "bucket", 100, None))


def test_grow_stage_bad_arguments() -> None:
    cores, feat, view = _grow_scene(0)
    small = np.zeros((9, 11, 3), np.float32)
    with pytest.raises(InvalidInputError, match="view"):
        _core.instrument_grow(small, feat, cores, view[:-1], 2, 8, "heap", None, None)
    with pytest.raises(InvalidInputError, match="small"):
        _core.instrument_grow(small[:-1], feat, cores, view, 2, 8, "heap", None, None)
    with pytest.raises(InvalidInputError, match="connectivity"):
        _core.instrument_grow(small, feat, cores, view, 2, 6, "heap", None, None)
    with pytest.raises(InvalidInputError, match="queue"):
        _core.instrument_grow(small, feat, cores, view, 2, 8, "fifo", None, None)
    with pytest.raises(InvalidInputError, match="grow_scale"):
        _core.instrument_grow(small, feat, cores, view, 0, 8, "heap", None, None)


# --------------------------------------------------------------- line stage


def _band_points(rng: np.random.Generator, slope: float, width: float, noise: float = 0.0,
                 gap: tuple[int, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Edge pixels of a bar rows 100 + slope·col and 100 + width + slope·col,
    columns 10..170 of a 240 × 200 image, and the bar as the region."""
    cols = np.arange(10, 170)
    if gap is not None:
        cols = cols[(cols < gap[0]) | (cols >= gap[1])]
    pts = []
    for a in (100.0, 100.0 + width):
        rows = a + slope * cols + rng.normal(0, noise, cols.size)
        pts.append(np.stack([np.round(rows), cols], axis=1))
    yy, xx = np.mgrid[0:240, 0:200]
    region = (yy >= 100 + slope * xx) & (yy <= 100 + width + slope * xx) & (xx >= 10) & (xx < 170)
    return np.concatenate(pts).astype(np.float64), region


@pytest.mark.parametrize("slope, width", [(0.0, 30.0), (0.2, 25.0), (-0.35, 40.0)])
def test_line_stage_finds_the_analytic_limbs(slope: float, width: float) -> None:
    pts, region = _band_points(np.random.default_rng(0), slope, width)
    pair = _fit_line_pair(pts, region.shape, None, region, DEFAULT, None, 20.0)
    assert pair is not None
    theta = math.atan2(-1.0, slope)  # normal of row = a + slope col: (cos θ, sin θ) ∝ (slope, -1)
    rhos = sorted(abs(ln.rho) for ln in pair.lines)
    want = sorted(abs(a) / math.hypot(1.0, slope) for a in (100.0, 100.0 + width))
    assert rhos == pytest.approx(want, abs=0.6)
    for ln in pair.lines:
        d = abs(ln.theta - theta) % math.pi
        assert min(d, math.pi - d) < math.radians(0.5)
        assert ln.length > 150


def test_line_stage_agrees_with_the_python_path() -> None:
    """The native stage and the numpy implementation kept by the public
    ``fit_line_pair`` give the same lines on noisy, gapped bands."""
    rng = np.random.default_rng(7)
    for trial in range(12):
        slope = rng.uniform(-0.5, 0.5)
        pts, region = _band_points(rng, slope, rng.uniform(15, 45), noise=rng.uniform(0, 1.5),
                                   gap=(60, 60 + int(rng.integers(0, 30))))
        native = _fit_line_pair(pts, region.shape, None, region, DEFAULT, None, 20.0)
        python = fit_line_pair(pts, region.shape, region=region)
        assert (native is None) == (python is None), trial
        if native is None or python is None:
            continue
        for a, b in zip(native.lines, python.lines):
            assert a.n_inliers == b.n_inliers
            np.testing.assert_allclose([a.rho, a.theta, *a.p0, *a.p1, a.rms], [b.rho, b.theta, *b.p0, *b.p1, b.rms],
                                       rtol=0, atol=1e-7)
        assert native.confidence == pytest.approx(python.confidence, abs=1e-9)


def test_longest_run_keeps_the_longest_gap_free_part() -> None:
    # 50 points on row 12 at columns 0..49, a gap of 25, 20 more: the run is
    # the first 50, exactly on the row
    cols = np.concatenate([np.arange(50), np.arange(75, 95)]).astype(np.float64)
    pts = np.stack([np.full(cols.size, 12.0), cols], axis=1)
    rho, theta, p0, p1, n, rms = _core.instrument_longest_run(pts, 10.0)
    assert n == 50 and rms == pytest.approx(0.0, abs=1e-9)
    assert sorted([p0[1], p1[1]]) == pytest.approx([0.0, 49.0], abs=1e-9)
    assert p0[0] == pytest.approx(12.0) and abs(rho) == pytest.approx(12.0)
    # a gap allowance wider than the hole joins the two parts
    assert _core.instrument_longest_run(pts, 30.0)[4] == 70
    assert _core.instrument_longest_run(pts[:1], 10.0) is None


def test_line_stage_bad_arguments() -> None:
    t = np.linspace(-np.pi / 2, np.pi / 2, 180, endpoint=False)
    pts = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [50.0, 3.0]])
    args = (t, np.cos(t), np.sin(t), None, 0.0, None, 8, 1.5, 15.0, 6.0, 0.25, 10.0, 20, 0.7, 0.5)
    with pytest.raises(InvalidInputError, match="outside the image"):
        _core.instrument_line_pairs(pts, (10, 10), *args)
    with pytest.raises(InvalidInputError, match="theta"):
        _core.instrument_line_pairs(pts, (60, 60), t, np.cos(t)[:-1], np.sin(t), *args[3:])
    with pytest.raises(InvalidInputError, match="region"):
        _core.instrument_line_pairs(pts, (60, 60), *args[:5], np.zeros((5, 5), bool), *args[6:])


# ----------------------------------------------------------- candidates stage


def _level_reference(feat: np.ndarray, high: np.ndarray, view: np.ndarray, t: int, min_px: int,
                     connectivity: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Labels, ρ, border sides, area and elongation by scipy / numpy: the
    sides of each region's pixels that face the image edge or another
    label (perimeter) and those that face the image edge or the outside
    of the view (border)."""
    structure = np.ones((3, 3)) if connectivity == 8 else None
    grey = ((feat <= t) | high) & view
    if min_px > 0:
        lab, _ = ndi.label(grey, structure)
        grey = grey & (np.bincount(lab.ravel())[lab] >= min_px)
        holes, _ = ndi.label(~grey)
        grey = (grey | ((holes > 0) & (np.bincount(holes.ravel())[holes] < min_px))) & view
    lab, n = ndi.label(grey, structure)
    h, w = lab.shape
    pad = np.pad(lab, 1, constant_values=-1)
    vpad = np.pad(view, 1, constant_values=False)
    perim = np.zeros(n + 1, np.int64)
    border = np.zeros(n + 1, np.int64)
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        nb = pad[1 + dr: 1 + dr + h, 1 + dc: 1 + dc + w]
        nv = vpad[1 + dr: 1 + dr + h, 1 + dc: 1 + dc + w]
        for i in range(1, n + 1):
            me = lab == i
            perim[i] += int((me & (nb != i)).sum())
            border[i] += int((me & ((nb == -1) | ~nv)).sum())
    rho = np.where(perim > 0, border / np.maximum(perim, 1), 0.0)
    rho[0] = 0.0
    area = np.bincount(lab.ravel(), minlength=n + 1)
    el = np.ones(n + 1)
    for i in range(1, n + 1):
        rc = np.argwhere(lab == i).astype(np.float64)
        if rc.shape[0] >= 2:
            ev = np.linalg.eigvalsh(np.cov(rc.T, bias=True))
            el[i] = math.sqrt(max(ev[1], 1e-9) / max(ev[0], 1e-9))
    return lab.astype(np.uint32), rho, border, area, el


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("connectivity", [4, 8])
def test_candidates_stage_matches_scipy(seed: int, connectivity: int) -> None:
    rng = np.random.default_rng(seed)
    feat = ndi.uniform_filter(rng.integers(0, 256, (40, 56)).astype(float), 5).astype(np.uint8)
    high = rng.random((40, 56)) < 0.01
    view = np.ones((40, 56), bool)
    view[:6, :6] = False
    view[-3:, 20:30] = False
    t = int(np.quantile(feat, 0.4))
    for min_px in (0, 6):
        lab, rho, border, area, el, con = _core.instrument_level(feat, high, view, None, t, min_px, connectivity,
                                                                 True, False)
        want = _level_reference(feat, high, view, t, min_px, connectivity)
        np.testing.assert_array_equal(lab, want[0])
        np.testing.assert_allclose(rho, want[1], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(border[1:], want[2][1:])  # entry 0 (the background) is unused
        np.testing.assert_array_equal(area[1:], want[3][1:])
        np.testing.assert_allclose(el[1:], want[4][1:], rtol=1e-6)
        assert con.size == 0


def test_candidates_stage_bad_arguments() -> None:
    feat = np.zeros((10, 12), np.uint8)
    ok = np.ones((10, 12), bool)
    with pytest.raises(InvalidInputError, match="view"):
        _core.instrument_level(feat, ok, ok[:-1], None, 10, 0, 8, False, False)
    with pytest.raises(InvalidInputError, match="image"):
        _core.instrument_level(feat, ok, ok, None, 10, 0, 8, False, True)
    with pytest.raises(InvalidInputError, match="connectivity"):
        _core.instrument_level(feat, ok, ok, None, 10, 0, 5, False, False)


# ------------------------------------------------------------- field of view


def _view_reference(dark: np.ndarray | None, shape: tuple[int, int], margin: int) -> np.ndarray:
    h, w = shape
    view = np.ones(shape, bool)
    if dark is not None:
        lab, _ = ndi.label(dark)  # 4-connected
        ring = np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))
        view = ~np.isin(lab, ring[ring > 0])
    m = min(margin, (min(h, w) - 1) // 2)
    if m <= 0:
        return view
    out = view.copy()
    out[:m] = out[-m:] = False
    out[:, :m] = out[:, -m:] = False
    if not view.all():
        out &= ~ndi.binary_dilation(~view, np.ones((2 * m + 1, 2 * m + 1), bool))
    return out


@pytest.mark.parametrize("margin", [0, 1, 3, 100])
def test_field_of_view_stage_matches_scipy(margin: int) -> None:
    yy, xx = np.mgrid[0:30, 0:40]
    dark = (yy - 15) ** 2 + (xx - 20) ** 2 > 14 ** 2  # a circular optic's corners
    dark[15, 20] = True  # dark inside the view stays in it
    for d in (dark, None):
        got = _core.instrument_view(d, (30, 40), margin)
        np.testing.assert_array_equal(got, _view_reference(d, (30, 40), margin))
    with pytest.raises(InvalidInputError, match="dark"):
        _core.instrument_view(dark, (30, 41), margin)


@pytest.mark.parametrize("seed", range(6))
def test_grow_stage_matches_its_steps_on_varied_frames(seed: int) -> None:
    """Frames whose size is not a multiple of the block, random views, many
    cores (blocks partly covered), one- and three-channel growing images of
    both sample types, both connectivities and queues, every block size up to
    4: the block classification, the seeds, the expansion and the filling of
    the native stage step by step against the numpy transcription."""
    rng = np.random.default_rng(1000 + seed)
    h, w = int(rng.integers(9, 30)), int(rng.integers(9, 30))
    cores = np.zeros((h, w), np.uint32)
    for lab in range(1, int(rng.integers(1, 5)) + 1):
        y, x = int(rng.integers(0, h - 3)), int(rng.integers(0, w - 3))
        cores[y: y + int(rng.integers(2, 9)), x: x + int(rng.integers(2, 9))] = lab
    cores[rng.random((h, w)) < 0.05] = 0  # holes
    feat = rng.integers(0, 256, (h, w)).astype(np.uint8)
    view = rng.random((h, w)) > 0.15
    view[: int(rng.integers(0, 6)), : int(rng.integers(0, 8))] = False  # a dark corner
    for k in (1, 2, 3, 4):
        hb, wb = h // k, w // k
        for channels, dtype in ((3, np.float32), (1, np.uint8)):
            if dtype == np.uint8:
                small = rng.integers(0, 256, (hb, wb, channels)).astype(np.uint8)
            else:
                small = rng.random((hb, wb, channels)).astype(np.float32)
            conn = int(rng.choice([4, 8]))
            queue = str(rng.choice(["heap", "bucket"]))
            bg_t = None if rng.random() < 0.3 else int(rng.integers(40, 220))
            fill_max = None if rng.random() < 0.3 else int(rng.integers(1, 30))
            got = _core.instrument_grow(small, feat, cores, view, k, conn, queue, bg_t, fill_max)
            want = _grow_reference(small, feat, cores, view, k, conn, queue, bg_t, fill_max)
            np.testing.assert_array_equal(
                got, want, err_msg=f"{h}x{w} k={k} C={channels} conn={conn} {queue} bg_t={bg_t} fill={fill_max}")
