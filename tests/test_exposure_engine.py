"""The native fusion engine against the composed implementation (issue 15, item 4).

:func:`chromaseg.exposure.fuse` runs uint8 frames on the fused native engine
(``chromaseg._core.FusionEngine``); the composed implementation —
``chromaseg.exposure.fusion._fuse_composed``, the pipeline assembled from the
public kernels (each tested against scipy / OpenCV / numpy references in
tests/test_fusion_kernels.py, test_pyramid.py and test_exposure*.py) — is
kept as the slow reference and as the path of uint16 / float frames. The
engine executes the same arithmetic, so the two must agree bit for bit, on
every configuration ``FusionParams`` exposes, on generated scenes of awkward
shapes; then the workspace rules (reuse across frames of one shape, never
across shapes, one per thread) and the cheap pre-check of a stream.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import pytest
from scipy import ndimage as ndi

from chromaseg import _core
from chromaseg import exposure as ex
from chromaseg.exposure import _engine
from chromaseg.exposure.activity import _activity_fft, _transfer, fft_activities
from chromaseg.exposure.fusion import _fuse_composed


def scene(h: int, w: int, seed: int, channels: int = 3) -> np.ndarray:
    """Radiance on [0, 1]: a ramp times a smooth texture (numpy / scipy only)."""
    rng = np.random.default_rng(seed)
    t = ndi.gaussian_filter(rng.random((h, w)), 1.5)
    t = (t - t.min()) / max(np.ptp(t), 1e-12)
    base = np.linspace(0.05, 1.0, w)[None, :] * (0.6 + 0.4 * t)
    if channels == 1:
        return base
    return np.stack([base * 0.95, base, base * 0.9], axis=-1)


def camera(radiance: np.ndarray, gain: float, offset: float = 0.0) -> np.ndarray:
    return np.clip(np.round(radiance * 255.0 * gain - offset), 0, 255).astype(np.uint8)


def bright_pair(h: int = 61, w: int = 83, seed: int = 0, channels: int = 3) -> tuple[np.ndarray, np.ndarray]:
    s = scene(h, w, seed, channels)
    return camera(s, 2.0), camera(s, 0.5)


def dark_pair(h: int = 61, w: int = 83, seed: int = 4) -> tuple[np.ndarray, np.ndarray]:
    s = scene(h, w, seed)
    return camera(s, 0.5, offset=20.0), camera(s, 2.0)


def composed(prim: np.ndarray, sec: np.ndarray, p: ex.FusionParams, homography: Any = None) -> ex.FusionResult:
    mat = None if homography is None else np.asarray(homography, dtype=np.float64)
    return _fuse_composed(prim, sec, p, mat, time.perf_counter())


def assert_same(a: ex.FusionResult, b: ex.FusionResult) -> None:
    assert a.restored == b.restored
    np.testing.assert_array_equal(a.image, b.image)
    assert a.image.dtype == b.image.dtype and a.image.shape == b.image.shape
    np.testing.assert_array_equal(a.saturation.mask, b.saturation.mask)
    np.testing.assert_array_equal(a.saturation.over, b.saturation.over)
    np.testing.assert_array_equal(a.saturation.under, b.saturation.under)
    np.testing.assert_array_equal(a.saturation.activity, b.saturation.activity)
    assert a.saturation.fraction == b.saturation.fraction
    assert a.saturation.needs_restoration == b.saturation.needs_restoration
    if a.restored:
        assert a.weights is not None and b.weights is not None
        np.testing.assert_array_equal(a.weights, b.weights)
        assert (a.lut is None) == (b.lut is None)
        if a.lut is not None and b.lut is not None:
            np.testing.assert_array_equal(a.lut, b.lut)
        assert a.ratio == b.ratio
        assert a.shift == b.shift


CONFIGS: dict[str, dict[str, Any]] = {
    "default": {},
    "full band": {"alignment_band": "full"},
    "half strength": {"alignment_strength": 0.5},
    "fft mirror": {"method": "fft"},
    "fft periodic": {"method": "fft", "boundary": "periodic"},
    "mask weights": {"weights": "mask"},
    "mask, no feather": {"weights": "mask", "feather": 0.0},
    "ratio": {"radiometric": "ratio"},
    "joint": {"radiometric": "joint"},
    "exposure values": {"radiometric": "exposure", "exposure_values": (10.0, 12.0)},
    "no alignment": {"radiometric": "none"},
    "no protect": {"protect": None},
    "absolute threshold": {"threshold_mode": "absolute", "threshold": 1e-3},
    "no median, no morphology": {"median_size": 1, "opening": 0, "dilation": 0},
    "median 3, level 3": {"median_size": 3, "alignment_level": 3},
    "one level": {"levels": 1},
    "two levels": {"levels": 2},
    "many levels": {"levels": 32},
    "short diffusion": {"n": 0.3},
}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_engine_equals_the_composed_pipeline(name: str) -> None:
    p = ex.DEFAULT.replace(**CONFIGS[name])
    for prim, sec in (bright_pair(), dark_pair()):
        r = ex.fuse(prim, sec, p)
        assert r.restored
        assert_same(r, composed(prim, sec, p))


def test_engine_equals_the_composed_pipeline_for_the_paper() -> None:
    for prim, sec in (bright_pair(), dark_pair(), bright_pair(40, 40, 3, channels=1)):
        r = ex.fuse(prim, sec, ex.PAPER)
        assert r.restored
        assert_same(r, composed(prim, sec, ex.PAPER))


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (7, 1), (2, 3), (5, 5), (33, 17), (64, 64), (97, 131)])
def test_engine_equals_the_composed_pipeline_on_awkward_shapes(shape: tuple[int, int]) -> None:
    h, w = shape
    for channels in (1, 3):
        prim, sec = bright_pair(h, w, seed=h * 7 + w, channels=channels)
        for p in (ex.DEFAULT, ex.PAPER, ex.DEFAULT.replace(alignment_band="full")):
            assert_same(ex.fuse(prim, sec, p), composed(prim, sec, p))


def test_engine_equals_the_composed_pipeline_with_geometric_alignment() -> None:
    prim, sec = bright_pair(72, 96, seed=5)
    c, s = np.cos(np.deg2rad(1.5)), np.sin(np.deg2rad(1.5))
    hmg = np.array([[c, -s, 3.0], [s, c, -2.0], [1e-5, -2e-5, 1.0]])
    for p in (ex.DEFAULT, ex.DEFAULT.replace(method="fft"), ex.PAPER):
        r = ex.fuse(prim, sec, p, homography=hmg)
        assert r.restored
        assert_same(r, composed(prim, sec, p, hmg))
    shifted = np.ascontiguousarray(np.roll(sec, (2, -3), axis=(0, 1)))
    p = ex.DEFAULT.replace(geometric="phase")
    r = ex.fuse(prim, shifted, p)
    assert r.shift is not None
    assert_same(r, composed(prim, shifted, p))


def test_engine_keeps_a_frame_that_needs_no_restoration() -> None:
    s = 0.25 + 0.5 * scene(48, 64, 9)  # radiance in [0.27, 0.75]: nothing clipped
    prim, sec = camera(s, 1.0), camera(s, 0.3)
    r = ex.fuse(prim, sec)
    assert not r.restored and r.image is prim
    assert_same(r, composed(prim, sec, ex.DEFAULT))


def test_constant_frames() -> None:
    for level in (0, 128, 255):
        prim = np.full((20, 30, 3), level, np.uint8)
        sec = np.full((20, 30, 3), 90, np.uint8)
        assert_same(ex.fuse(prim, sec), composed(prim, sec, ex.DEFAULT))


# --------------------------------------------------------------------------
# workspaces
# --------------------------------------------------------------------------


def test_a_stream_reuses_one_workspace_and_matches_fresh_fusions() -> None:
    fuser = ex.ExposureFuser(skip_below=0.0)
    pairs = [bright_pair(50, 70, seed=k) for k in range(4)] + [dark_pair(50, 70, seed=k) for k in range(3)]
    engines = set()
    for prim, sec in pairs:
        r = fuser.process(prim, sec)
        engines.add(id(fuser._engine))
        assert_same(r, composed(prim, sec, fuser.params))
    assert len(engines) == 1
    assert fuser.frames == len(pairs)


def test_a_workspace_is_never_used_for_another_shape() -> None:
    fuser = ex.ExposureFuser(skip_below=0.0)
    a = bright_pair(40, 60, seed=1)
    b = bright_pair(60, 40, seed=2)  # the same number of samples, transposed
    c = bright_pair(40, 60, seed=3, channels=1)
    for prim, sec in (a, b, c, a):
        r = fuser.process(prim, sec)
        assert fuser._engine.shape[:2] == prim.shape[:2]
        assert_same(r, composed(prim, sec, fuser.params))
    # the engine itself refuses a frame of another shape, even of the same size
    eng = _engine.new_engine((40, 60, 3), ex.DEFAULT)
    with pytest.raises(ValueError, match="does not match the workspace"):
        eng.detect(b[0])
    eng.detect(a[0])
    with pytest.raises(ValueError, match="does not match the workspace"):
        eng.blend(a[0], b[1], "none")


def check_many(fn: Any, pairs: list[tuple[np.ndarray, np.ndarray]], expected: list[np.ndarray], rounds: int) -> None:
    for _ in range(rounds):
        for (prim, sec), want in zip(pairs, expected):
            np.testing.assert_array_equal(fn(prim, sec).image, want)


def in_threads(work: Any, n: int) -> list[BaseException]:
    """Run ``work`` in ``n`` threads at once; the exceptions they raised."""
    errors: list[BaseException] = []

    def run() -> None:
        try:
            work()
        except BaseException as e:  # pragma: no cover - reported by the caller
            errors.append(e)

    threads = [threading.Thread(target=run) for _ in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return errors


def test_fuse_keeps_workspaces_per_shape_and_thread() -> None:
    pairs = [bright_pair(30 + 5 * k, 44, seed=k) for k in range(3)]
    expected = [composed(p, s, ex.DEFAULT).image for p, s in pairs]
    errors = in_threads(lambda: check_many(ex.fuse, pairs, expected, 5), 3)
    assert not errors, errors
    # at most CACHE_SIZE workspaces are kept per thread
    for k in range(_engine.CACHE_SIZE + 3):
        prim, sec = bright_pair(20 + k, 20, seed=k)
        ex.fuse(prim, sec)
    assert len(_engine._local.cache) == _engine.CACHE_SIZE


def test_engine_pass_times_are_reported() -> None:
    prim, sec = bright_pair(64, 80)
    eng = _engine.cached_engine(prim.shape, ex.DEFAULT)
    ex.fuse(prim, sec)
    times = dict(eng.pass_times())
    assert set(times) >= {"luma+activity", "median", "classes", "morphology", "weights", "pyramid blend + finish"}
    assert all(v >= 0.0 for v in times.values()) and sum(times.values()) > 0.0


# --------------------------------------------------------------------------
# the stream's pre-check and the FFT path
# --------------------------------------------------------------------------


@pytest.mark.parametrize("channels", [1, 3])
def test_clipped_count_equals_a_numpy_count(channels: int) -> None:
    rng = np.random.default_rng(channels)
    f = rng.integers(0, 256, (37, 53, 3)).astype(np.uint8)
    f[:10] = 255
    f[-5:] = 0
    if channels == 1:
        f = np.ascontiguousarray(f[:, :, :1])
        y = f[:, :, 0].astype(np.float32) / np.float32(255.0)
    else:
        # Rec. 601 in float32, the order of chromaseg.color.luminance
        x = f.astype(np.float32)
        y = (np.float32(0.299 / 255) * x[..., 0] + np.float32(0.587 / 255) * x[..., 1]) + np.float32(0.114 / 255) * x[..., 2]
    for hi, lo in ((0.97, 0.03), (0.5, 0.5), (1.0, 0.0)):
        want = int(np.count_nonzero((y >= np.float32(hi)) | (y <= np.float32(lo))))
        assert _core.clipped_count(f, hi, lo) == want


def test_the_pre_check_skips_well_exposed_frames_without_detection() -> None:
    s = 0.25 + 0.5 * scene(48, 64, 2)
    fuser = ex.ExposureFuser()
    r = fuser.process(camera(s, 1.0), camera(s, 0.3))
    assert not r.restored and fuser.skipped == 1
    assert fuser._engine is None  # the detection never ran
    r = fuser.process(*bright_pair(48, 64))
    assert r.restored and fuser.restored == 1


def test_fft_activities_batched_or_not_and_transfer_functions_cached() -> None:
    prim, sec = bright_pair(45, 70, seed=6)
    y = [ex.activity(f, 5.0, method="fft") for f in (prim, sec)]
    for boundary in ("mirror", "periodic"):
        a, b = fft_activities(prim, sec, 5.0, boundary)
        one = fft_activities(prim, None, 5.0, boundary)[0]
        assert b is not None
        np.testing.assert_allclose(a, one, rtol=0, atol=1e-7)
        a2, b2 = fft_activities(prim, sec, 5.0, boundary, batched=True)
        assert b2 is not None
        np.testing.assert_allclose(a2, a, rtol=0, atol=1e-7)
        np.testing.assert_allclose(b2, b, rtol=0, atol=1e-7)
        if boundary == "mirror":
            np.testing.assert_allclose(a, y[0], rtol=0, atol=1e-7)
            np.testing.assert_allclose(b, y[1], rtol=0, atol=1e-7)
    before = _transfer.cache_info().hits
    _activity_fft(np.zeros((45, 70)), 5.0, "mirror")
    assert _transfer.cache_info().hits == before + 1
    with pytest.raises(ValueError):
        _transfer(45, 70, 5.0, "mirror")[0, 0] = 1.0  # read-only


def test_one_fuser_shared_by_threads_takes_turns() -> None:
    fuser = ex.ExposureFuser(skip_below=0.0)
    pairs = [bright_pair(40, 56, seed=k) for k in range(3)]
    expected = [composed(p, s, fuser.params).image for p, s in pairs]
    errors = in_threads(lambda: check_many(fuser.process, pairs, expected, 4), 3)
    assert not errors, errors


def test_the_engine_allocates_by_the_frame_and_blends_only_after_a_detection() -> None:
    # a declared shape alone allocates nothing; an impossible one is refused
    big = _engine.new_engine((1 << 20, 1 << 20, 3), ex.DEFAULT)
    assert big.shape == (1 << 20, 1 << 20, 3)
    with pytest.raises(ValueError, match="does not match the workspace"):
        big.detect(np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(ValueError, match="too large"):
        _engine.new_engine((1 << 40, 1 << 40, 3), ex.DEFAULT)
    prim, sec = bright_pair(20, 24)
    eng = _engine.new_engine(prim.shape, ex.DEFAULT)
    with pytest.raises(ValueError, match="detect"):
        eng.blend(prim, sec, "none")
