"""Every reproducer of the hardening issue, as a test: no input may abort the
process, leak an undocumented exception, return NaN / inf or make memory and
time depend on a value inside it rather than on its size.

The file and label cases that used to abort or allocate terabytes run in a
subprocess with an address-space cap, so a regression fails the test instead
of killing the test run.
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import textwrap
import zlib
from pathlib import Path

import numpy as np
import pytest

import chromaseg
from chromaseg import (
    DatabaseError,
    ImageTooLargeError,
    InvalidDtypeError,
    InvalidInputError,
    color,
    edges,
    exposure,
    filters,
    instrument,
    io,
    metrics,
    pyramid,
    regions,
    sky,
    threshold,
)


def _chunk(t: bytes, d: bytes) -> bytes:
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))


def _png(w: int, h: int, depth: int = 8, ctype: int = 2, interlace: int = 0, idat: bytes = bytes(16)) -> bytes:
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, ctype, 0, 0, interlace))
            + _chunk(b"IDAT", zlib.compress(idat)) + _chunk(b"IEND", b""))


def _capped(code: str, memory_mb: int = 1500, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter whose address space is capped at
    its baseline plus ``memory_mb``; prints of the snippet are returned."""
    prelude = textwrap.dedent(f"""
        import resource
        import numpy as np, chromaseg
        vm = next(int(l.split()[1]) for l in open('/proc/self/status') if l.startswith('VmSize'))
        cap = (vm + {memory_mb} * 1024) * 1024
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    """)
    env = dict(os.environ, RUST_BACKTRACE="0", MALLOC_ARENA_MAX="2")
    return subprocess.run([sys.executable, "-c", prelude + textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout, env=env)


def _expect_in_subprocess(code: str, expected: str) -> None:
    r = _capped(code)
    assert r.returncode == 0, f"exit {r.returncode}: {r.stderr[-800:]}"
    assert expected in r.stdout, r.stdout + r.stderr[-800:]


# ------------------------------------------------------------ 1. files


BOMBS = {
    "rgb8 100000x100000": _png(100000, 100000),
    "rgba16 65535x65535": _png(65535, 65535, depth=16, ctype=6),
    "interlaced 100000x100000": _png(100000, 100000, interlace=1),
    "grey 16384x16384": _png(16384, 16384, ctype=0),
}


@pytest.mark.parametrize("name", sorted(BOMBS))
def test_decompression_bomb_png_is_refused_before_allocation(tmp_path: Path, name: str) -> None:
    p = tmp_path / "bomb.png"
    p.write_bytes(BOMBS[name])
    for mode in ("rgb", "gray", "unchanged"):
        _expect_in_subprocess(f"""
            from chromaseg import io, ImageTooLargeError
            try:
                io.imread({str(p)!r}, mode={mode!r})
            except ImageTooLargeError as e:
                print("refused", e)
        """, "refused")


def _tiff(w: int, h: int) -> bytes:
    entries = [(256, 4, 1, w), (257, 4, 1, h), (258, 3, 1, 8), (259, 3, 1, 1), (262, 3, 1, 1),
               (273, 4, 1, 8), (277, 3, 1, 1), (278, 4, 1, h), (279, 4, 1, 16)]
    ifd = struct.pack("<H", len(entries)) + b"".join(struct.pack("<HHII", *e) for e in entries) + b"\0\0\0\0"
    return b"II*\0" + struct.pack("<I", 8 + 16) + bytes(16) + ifd


def _refused_in_subprocess(path: Path) -> None:
    _expect_in_subprocess(f"""
        from chromaseg import io, DecodeError
        try:
            io.imread({str(path)!r})
        except DecodeError as e:
            print("refused", type(e).__name__)
    """, "refused")


@pytest.mark.parametrize("side", [10**5, 10**6])
def test_huge_tiff_is_refused(tmp_path: Path, side: int) -> None:
    p = tmp_path / "big.tif"
    p.write_bytes(_tiff(side, side))
    _refused_in_subprocess(p)


def test_huge_jpeg_is_refused(tmp_path: Path) -> None:
    cv2 = pytest.importorskip("cv2")
    ok, buf = cv2.imencode(".jpg", np.zeros((8, 8, 3), np.uint8))
    b = bytearray(buf.tobytes())
    i = b.find(b"\xff\xc0")  # SOF0: length(2) precision(1) height(2) width(2)
    b[i + 5:i + 9] = struct.pack(">HH", 65500, 65500)
    p = tmp_path / "big.jpg"
    p.write_bytes(bytes(b))
    _refused_in_subprocess(p)


def test_valid_png_over_the_pixel_limit(tmp_path: Path) -> None:
    """A real, fully valid 8193 x 8193 grey PNG (67 M pixels, a few hundred
    KB on disk): over the default limit, accepted with a larger one."""
    w = h = 8193
    row = b"\x00" + bytes(w)
    comp = zlib.compressobj(9)
    data = b"".join(comp.compress(row) for _ in range(h)) + comp.flush()
    p = tmp_path / "valid.png"
    p.write_bytes(b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
                  + _chunk(b"IDAT", data) + _chunk(b"IEND", b""))
    assert p.stat().st_size < 1_000_000
    with pytest.raises(ImageTooLargeError, match="max_pixels"):
        io.imread(p)
    a = io.imread(p, mode="gray", max_pixels=w * h)
    assert a.shape == (h, w) and a.dtype == np.uint8 and int(a.max()) == 0


def test_reading_a_stream_stops_at_the_stream_limit() -> None:
    _expect_in_subprocess("""
        from chromaseg import io, ImageTooLargeError
        try:
            io.imread('/dev/zero')
        except ImageTooLargeError as e:
            print("refused", e)
    """, "refused")


@pytest.mark.parametrize("bad", [-1, 0, 1.5, True, "10", 2**64])
def test_max_pixels_is_validated(tmp_path: Path, bad: object) -> None:
    p = tmp_path / "a.png"
    io.imwrite(p, np.zeros((2, 2), np.uint8))
    with pytest.raises(InvalidInputError, match="max_pixels"):
        io.imread(p, max_pixels=bad)  # type: ignore[arg-type]


def test_mutated_small_files_never_abort(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    src = tmp_path / "v.png"
    io.imwrite(src, rng.integers(0, 256, (9, 11, 3)).astype(np.uint8))
    raw = src.read_bytes()
    paths = []
    for k in range(60):
        b = bytearray(raw)
        for _ in range(2):
            i = int(rng.integers(len(b)))
            b[i : i + 4] = b"\x7f\xff\xff\xff"
        q = tmp_path / f"m{k}.png"
        q.write_bytes(bytes(b))
        paths.append(str(q))
    _expect_in_subprocess(f"""
        from chromaseg import io, DecodeError
        n = 0
        for p in {paths!r}:
            try:
                io.imread(p)
            except DecodeError:
                pass
            n += 1
        print("survived", n)
    """, "survived 60")


# ------------------------------------------------------------ 2. labels


def _sparse() -> np.ndarray:
    lab = np.zeros((4, 4), np.uint32)
    lab[0, 0] = 2**32 - 1
    return lab


@pytest.mark.parametrize("call", [
    "regions.region_graph(l)",
    "regions.color_histograms(l, np.zeros((4, 4, 3), np.uint8))",
    "regions.code_histograms(l, np.zeros((4, 4, 1), np.uint8), 4)",
    "regions.merge_regions(l, [[0, 1]])",
    "instrument.border_ratios(l)",
    "sky.region_descriptors(np.zeros((4, 4, 3), np.uint8), l, 'rgb')",
    "metrics.oracle_labels(l, l > 0)",
    "metrics.oracle_scores(l, l > 0)",
    "sky.region_targets(l, l > 0)",
])
def test_label_values_do_not_decide_memory(call: str) -> None:
    _expect_in_subprocess(f"""
        from chromaseg import regions, instrument, sky, metrics, InvalidInputError
        l = np.zeros((4, 4), np.uint32); l[0, 0] = 2**32 - 1
        try:
            {call}
        except InvalidInputError as e:
            print("refused", e)
    """, "refused")


def test_labels_below_the_limit_still_work() -> None:
    lab = np.zeros((4, 4), np.uint32)
    lab[0, 0] = 1023  # max(16 pixels, 1024) - 1: the largest label allowed
    g = regions.region_graph(lab)
    assert g.n_regions == 1024 and int(g.area[1023]) == 1 and int(g.area[0]) == 15
    lab[0, 0] = 1024
    with pytest.raises(InvalidInputError, match="relabel"):
        regions.region_graph(lab)


@pytest.mark.parametrize("n", [2**63, 2**62, 2**40])
def test_n_regions_is_bounded(n: int) -> None:
    with pytest.raises(InvalidInputError):
        regions.region_graph(np.zeros((4, 4), np.uint32), n_regions=n)


def test_histogram_table_size_is_bounded() -> None:
    lab = np.arange(1024, dtype=np.uint32).reshape(32, 32)
    with pytest.raises(InvalidInputError, match="cells"):
        regions.color_histograms(lab, np.zeros((32, 32, 3), np.uint8), 256)


# ------------------------------------------------------------ 3. model loader


def _model(tmp_path: Path) -> Path:
    m = np.zeros((32, 32), bool)
    m[:16] = True
    g = np.random.default_rng(0)
    img = np.where(m[..., None], [90, 140, 230], [60, 70, 50]).astype(np.uint8) + g.integers(0, 9, (32, 32, 3)).astype(np.uint8)
    clf = sky.SkyClassifier(min_region=5).fit([img], [m])
    p = tmp_path / "m.npz"
    clf.save(p)
    return p


def _arrays(p: Path) -> dict[str, np.ndarray]:
    with np.load(p, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _with_header(p: Path, out: Path, **changes: object) -> Path:
    a = _arrays(p)
    h = json.loads(a["header"].tobytes().decode())
    for k, v in changes.items():
        if k.startswith("settings."):
            h["settings"][k.split(".", 1)[1]] = v
        else:
            h[k] = v
    a["header"] = np.frombuffer(json.dumps(h).encode(), np.uint8)
    np.savez(out, **a)  # type: ignore[arg-type]
    return out


def test_header_that_is_not_an_object(tmp_path: Path) -> None:
    p = tmp_path / "h.npz"
    np.savez(p, header=np.frombuffer(b"[]", np.uint8))
    with pytest.raises(DatabaseError):
        sky.SkyClassifier.load(p)
    with pytest.raises(DatabaseError):
        sky.LearningDatabase.load(p)


@pytest.mark.parametrize("change", [
    {"params": 3}, {"params": None}, {"n_regions": None}, {"n_regions": "12"}, {"n_bins": None},
    {"n_bins": "x"}, {"descriptor": 5}, {"settings.min_size": 1e300}, {"settings.k": 0},
    {"settings.k": "5"}, {"settings.q": -1}, {"settings.refine": "yes"}, {"settings.nonsense": 1},
    {"settings.levels": 10**30}, {"version": True}, {"settings.texture_params": [1]},
])
def test_malformed_header_fields_raise_database_error(tmp_path: Path, change: dict[str, object]) -> None:
    good = _model(tmp_path)
    bad = _with_header(good, tmp_path / "bad.npz", **change)
    with pytest.raises(DatabaseError):
        sky.SkyClassifier.load(bad)


def test_structured_and_foreign_member_dtypes(tmp_path: Path) -> None:
    good = _model(tmp_path)
    for key, value in [("hist", np.zeros((2, 2), dtype=[("a", "f4")])), ("hist", np.zeros((2, 2), np.complex64)),
                       ("sky", np.array(["s", "t"])), ("sizes", np.zeros(3, np.float64))]:
        a = _arrays(good)
        a[key] = value
        p = tmp_path / f"{key}.npz"
        np.savez(p, **a)  # type: ignore[arg-type]
        with pytest.raises(DatabaseError):
            sky.SkyClassifier.load(p)


def test_member_declaring_a_huge_shape_is_refused_before_allocation(tmp_path: Path) -> None:
    import io as pyio
    import zipfile

    good = _model(tmp_path)
    hdr = "{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000000,), }"
    hdr += " " * (118 - len(hdr)) + "\n"
    npy = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(hdr)) + hdr.encode()
    buf = pyio.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for k, v in _arrays(good).items():
            if k != "hist":
                b = pyio.BytesIO()
                np.save(b, v)
                zf.writestr(k + ".npy", b.getvalue())
        zf.writestr("hist.npy", npy)
    p = tmp_path / "huge.npz"
    p.write_bytes(buf.getvalue())
    _expect_in_subprocess(f"""
        from chromaseg import sky, DatabaseError
        try:
            sky.SkyClassifier.load({str(p)!r})
        except DatabaseError as e:
            print("refused", e)
    """, "refused")


def test_a_valid_model_still_loads_and_predicts(tmp_path: Path) -> None:
    p = _model(tmp_path)
    clf = sky.SkyClassifier.load(p)
    img = np.where(np.arange(32)[:, None, None] < 16, [90, 140, 230], [60, 70, 50]).astype(np.uint8)
    img = np.broadcast_to(img, (32, 32, 3)).copy()
    pred = clf.predict(img)
    assert pred[:12].mean() > 0.9 and pred[20:].mean() < 0.1


# ------------------------------------------------------------ 4-5. parameters


IMG = np.random.default_rng(3).integers(0, 256, (24, 32, 3)).astype(np.uint8)
MASK = np.zeros((24, 32), bool)
MASK[5:15, 8:20] = True


@pytest.mark.parametrize("call", [
    lambda: color.invariant(IMG, "affine", max_iter=10**30),
    lambda: regions.srm(IMG, float("nan")),
    lambda: filters.sigma_filter(IMG, half_window=-1),
    lambda: filters.sigma_filter(IMG, iterations=2**31),
    lambda: filters.sigma_filter(IMG, fallback=None),  # type: ignore[arg-type]
    lambda: regions.remove_small_objects(MASK, 10**30),
    lambda: regions.remove_small_holes(MASK, 10**30),
    lambda: edges.hough_line_peaks(*edges.hough_line(MASK), min_distance=10**30),
    lambda: regions.color_histograms(np.zeros((24, 32), np.uint32), IMG, 10**30),
    lambda: regions.code_histograms(np.zeros((24, 32), np.uint32), np.zeros((24, 32, 1), np.uint8), 10**30),
    lambda: instrument.fit_line_pair(np.argwhere(MASK), MASK.shape, n_theta=float("nan")),  # type: ignore[arg-type]
    lambda: instrument.fit_line_pair(np.argwhere(MASK), MASK.shape, n_theta=2**31),
    lambda: threshold.smooth_histogram(np.ones(256), sigma=2**31),
    lambda: threshold.smooth_histogram(np.ones(256), sigma="1"),  # type: ignore[arg-type]
    lambda: color.purity(IMG, channel_axis=0.5),  # type: ignore[arg-type]
    lambda: color.exponential_transform(IMG.astype(float) / 255, channel_axis=[1]),  # type: ignore[arg-type]
    lambda: pyramid.gaussian_pyramid(IMG, 2**31, channel_axis=-1),
    lambda: pyramid.laplacian_pyramid(IMG, 2**31, channel_axis=-1),
    lambda: chromaseg.set_num_threads(100000),
    lambda: chromaseg.set_num_threads(0),
    lambda: instrument.segment(IMG, roi="not a roi"),  # type: ignore[arg-type]
    lambda: regions.region_graph(np.zeros((4, 4), np.uint8)).merge_similar(None),  # type: ignore[arg-type]
])
def test_bad_parameters_raise_documented_errors(call: object) -> None:
    with pytest.raises((InvalidInputError, InvalidDtypeError)):
        call()  # type: ignore[operator]


def test_large_iteration_counts_are_clamped_exactly() -> None:
    """Counts past the point where the result stops changing are clamped,
    so they cost no more time and give the same result."""
    m = np.zeros((6, 9), bool)
    m[2, 3] = True
    big = filters.binary_dilation(m, iterations=2**40)
    assert big.all()
    np.testing.assert_array_equal(big, filters.binary_dilation(m, iterations=6 + 9 + 1))
    np.testing.assert_array_equal(filters.binary_erosion(~m, iterations=2**40), filters.binary_erosion(~m, iterations=16))
    np.testing.assert_array_equal(filters.binary_dilation(m, 2**40), filters.binary_dilation(m, 15))
    np.testing.assert_array_equal(filters.binary_erosion(MASK, 10**30), np.zeros_like(MASK))
    np.testing.assert_array_equal(filters.binary_dilation(MASK, iterations=10**30), filters.binary_dilation(MASK, 57))
    np.testing.assert_array_equal(filters.boundary_band(MASK, 10**30, 1), filters.boundary_band(MASK, 56, 1))


def test_hough_peak_windows_wider_than_the_accumulator() -> None:
    """min_distance = 2**31 - 1 used to allocate a window of that size and
    abort; wider than the accumulator it is clamped, as scikit-image's
    result confirms."""
    from skimage.transform import hough_line_peaks

    m = np.zeros((40, 40), bool)
    m[10, :] = True
    m[:, 20] = True
    h, a, d = edges.hough_line(m)
    ours = edges.hough_line_peaks(h, a, d, min_distance=2**31 - 1)
    ref = hough_line_peaks(h.astype(np.int64), a, d, min_distance=h.shape[0])
    np.testing.assert_array_equal(ours[0], ref[0])
    np.testing.assert_allclose(ours[1], ref[1])


def test_huge_min_size_merges_everything() -> None:
    """``min_size`` larger than the image: every region is small, so SRM's
    small-region pass leaves one region (no OverflowError)."""
    assert regions.srm(IMG, 32, min_size=10**30).n_regions == 1


# ------------------------------------------------------------ 6. no NaN / inf out


@pytest.mark.parametrize("call", [
    lambda: sky.bhattacharyya([[np.nan, 0.0]], [[1.0, 0.0]]),
    lambda: sky.bhattacharyya([[np.inf, 0.0]], [[1.0, 0.0]]),
    lambda: sky.msrc([[np.nan]], [[0.5]]),
    lambda: sky.knn([[np.inf, 0.2]], np.array([True, False])),
    lambda: sky.LearningDatabase("rgb", {}).add(np.full((1, 4096), np.nan, np.float32), np.array([True])),
    lambda: edges.hough_line_peaks(*edges.hough_line(MASK)[:1], np.full(180, np.nan), edges.hough_line(MASK)[2]),
    lambda: edges.fit_line(np.full((5, 2), 1e300) * np.arange(5)[:, None]),
    lambda: instrument.deinterlace(np.full((4, 4), np.nan)),
    lambda: exposure.exposure_ratio(float("nan"), 1.0),
    lambda: exposure.next_exposure_value(float("inf"), 0.5, 0.5),
    lambda: exposure.secondary_exposure_value(float("nan")),
    lambda: exposure.exposure_time(-1e300, 2.8),
    lambda: exposure.intensity_mapping(IMG, IMG, white=float("nan")),
])
def test_non_finite_inputs_are_refused(call: object) -> None:
    with pytest.raises((InvalidInputError, InvalidDtypeError)):
        call()  # type: ignore[operator]


def test_di_zenzo_stays_finite_on_huge_values() -> None:
    img = np.zeros((8, 8, 3))
    img[4, 4] = 1e300
    try:
        strength, direction = edges.di_zenzo(img)
    except InvalidInputError:
        return
    assert np.isfinite(strength).all() and np.isfinite(direction).all()


# ------------------------------------------------------------ 7. float range


@pytest.mark.parametrize("value", [-0.5, 1.5, 1e300, np.nan])
@pytest.mark.parametrize("call", [
    lambda a: sky.lens_roi(a),
    lambda a: sky.region_descriptors(a, np.zeros(a.shape[:2], np.uint32), "rgb"),
    lambda a: sky.SkyClassifier().fit([a], [np.zeros(a.shape[:2], bool)]),
    lambda a: sky.SkyClassifier.paper().predict(a) if False else sky.simplify(a),
])
def test_float_range_contract(call: object, value: float) -> None:
    a = np.full((16, 16, 3), 0.5)
    a[3, 4, 1] = value
    with pytest.raises(InvalidInputError):
        call(a)  # type: ignore[operator]


def test_float_range_contract_in_predict(tmp_path: Path) -> None:
    clf = sky.SkyClassifier.load(_model(tmp_path))
    a = np.full((16, 16, 3), 0.5)
    a[0, 0, 0] = 1.5
    with pytest.raises(InvalidInputError):
        clf.predict(a)
    with pytest.raises(InvalidInputError):
        clf.predict_regions(a)


# ------------------------------------------------------------ 8. object types


@pytest.mark.parametrize("call", [
    lambda: instrument.segment(IMG, params=1),  # type: ignore[arg-type]
    lambda: instrument.InstrumentTracker(params=1),  # type: ignore[arg-type]
    lambda: instrument.overlay(IMG, 0),  # type: ignore[arg-type]
    lambda: instrument.grey_maps(IMG, direction=np.int64(3)),  # type: ignore[arg-type]
    lambda: exposure.fuse(IMG, IMG, params=np.zeros(3)),  # type: ignore[arg-type]
    lambda: exposure.ExposureFuser(params="x"),  # type: ignore[arg-type]
    lambda: instrument.InstrumentParams(n_theta=float("inf")),  # type: ignore[arg-type]
    lambda: instrument.InstrumentParams(connectivity=np.zeros((2, 2))),  # type: ignore[arg-type]
    lambda: exposure.FusionParams(geometric=np.zeros((2, 2))),  # type: ignore[arg-type]
])
def test_wrong_object_types(call: object) -> None:
    with pytest.raises((InvalidInputError, InvalidDtypeError)):
        call()  # type: ignore[operator]


def test_database_subset_checks_its_selection() -> None:
    db = sky.LearningDatabase("rgb", {})
    db.add(np.random.default_rng(0).random((4, 4096)).astype(np.float32) / 64, np.array([True, False, True, False]))
    for keep in (np.ones(4), np.array([True]), [0, 9], [-5], "x"):
        with pytest.raises(InvalidInputError):
            db.subset(keep)
    assert len(db.subset(np.array([True, False, True, False]))) == 2 and len(db.subset([3])) == 1


def test_every_parameter_field_has_a_rule() -> None:
    import dataclasses

    from chromaseg import exposure as ex
    from chromaseg import instrument as ins

    assert {f.name for f in dataclasses.fields(ins.InstrumentParams)} == set(ins._RULES)
    assert {f.name for f in dataclasses.fields(ex.FusionParams)} == set(ex._RULES)


def test_native_and_python_region_limits_agree() -> None:
    from chromaseg import _validate

    lab = np.zeros((2, 2), np.uint32)
    lab[0, 0] = _validate.MIN_REGION_LIMIT - 1
    assert regions.region_graph(lab).n_regions == _validate.MIN_REGION_LIMIT
    with pytest.raises(InvalidInputError):
        regions.region_graph(np.zeros((2, 2), np.uint32), n_regions=_validate.MIN_REGION_LIMIT + 1)


def test_abandoned_frame_stream_releases_its_thread(tmp_path: Path) -> None:
    """A consumer that stops reading (here after one of two frames, with the
    queue full and the end marker still to hand over) must not leave the
    decoding thread blocked forever (a fuzz run leaked thousands)."""
    import threading
    import time

    from chromaseg import batch

    for k in range(2):
        io.imwrite(tmp_path / f"f{k}.png", np.zeros((4, 4, 3), np.uint8))
    before = sum(t.name == "chromaseg-prefetch" for t in threading.enumerate())
    stream = batch.iter_frames([str(tmp_path / "f0.png"), str(tmp_path / "f1.png")], prefetch=1)
    next(stream)
    time.sleep(0.3)  # the thread has queued the second frame and waits to queue the end
    stream.close()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        if sum(t.name == "chromaseg-prefetch" for t in threading.enumerate()) == before:
            break
        time.sleep(0.05)
    assert sum(t.name == "chromaseg-prefetch" for t in threading.enumerate()) == before
