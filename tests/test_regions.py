"""chromaseg.regions against independent references: the slow transcriptions
in tests/reference_regions.py, dpm-srm (Fiji semantics), scikit-image,
numpy bincount and OpenCV's Bhattacharyya distance."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from skimage.measure import label as cc_label
from skimage.measure import regionprops

import chromaseg
from chromaseg import regions as cr
from chromaseg.errors import InvalidDtypeError, InvalidInputError

sys.path.insert(0, str(Path(__file__).resolve().parent))
import reference_regions as ref  # noqa: E402
from threads_helpers import run_concurrently, ticks_during  # noqa: E402

# ------------------------------------------------------------------ helpers


def same_partition(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two label images define the same partition (up to renaming)."""
    a = a.ravel().astype(np.int64)
    b = b.ravel().astype(np.int64)
    pairs = np.unique(np.stack([a, b], axis=1), axis=0)
    return len(pairs) == len(np.unique(a)) == len(np.unique(b))


def raster_order(labels: np.ndarray) -> bool:
    """Labels 0..R-1 numbered by the raster order of each region's first pixel."""
    flat = labels.ravel()
    _, first = np.unique(flat, return_index=True)
    order = flat[np.sort(first)]
    return bool(np.array_equal(order, np.arange(len(order))))


def tie_image(rng: np.random.Generator, h: int, w: int, c: int, levels: int = 6, step: int = 40) -> np.ndarray:
    """Coarse levels: many equal keys, so the tie order matters."""
    return (rng.integers(0, levels, (h, w, c)) * step).astype(np.uint8)


def blocks_image(rng: np.random.Generator, h: int, w: int, c: int = 1, noise: int = 3) -> np.ndarray:
    """Piecewise-constant blocks of distinct levels plus small noise."""
    levels = rng.permutation(np.arange(20, 240, 21))
    img = np.zeros((h, w, c), np.int32)
    k = 0
    for r0 in range(0, h, max(1, h // 3)):
        for c0 in range(0, w, max(1, w // 3)):
            img[r0 : r0 + h // 3 or h, c0 : c0 + w // 3 or w] = levels[k % len(levels)] + 7 * np.arange(c)
            k += 1
    img = img + rng.integers(-noise, noise + 1, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def ref_kwargs(kw: dict, n: int) -> dict:
    """chromaseg.srm keywords -> srm_slow keywords."""
    out = dict(kw)
    if "small_regions" in out:
        out["small_pass"] = out.pop("small_regions")
    ms = out.get("min_size", 0)
    if isinstance(ms, float) and not ms.is_integer():
        out["min_size"] = int(np.floor(ms * n))
    return out


VARIANTS = {
    "paper": {},
    "fiji": cr.FIJI,
    "nielsen": cr.NIELSEN,
    "reference-nonstrict": {"log_delta": "reference", "factor": 0.5},
    "nielsen-order-sorted-pass": {"tie_order": "nielsen", "min_size": 4, "small_regions": "sorted"},
    "fiji-order-nielsen-pass": {"min_size": 3, "small_regions": "nielsen", "strict": True},
}

# --------------------------------------------------------------------- SRM


@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("channels", [1, 2, 3, 5])
def test_srm_matches_slow_transcription(rng: np.random.Generator, variant: str, channels: int) -> None:
    kw = VARIANTS[variant]
    for trial in range(12):
        h, w = (int(v) for v in rng.integers(1, 16, 2))
        img = tie_image(rng, h, w, channels)
        q = float(rng.choice([0.5, 4.0, 32.0, 256.0]))
        got = cr.srm(img, q, **kw)
        want = ref.srm_slow(img, q, **ref_kwargs(kw, h * w))
        assert got.labels.dtype == np.uint32 and got.labels.shape == (h, w)
        np.testing.assert_array_equal(got.labels, want, err_msg=f"{variant} trial {trial} q={q}")
        np.testing.assert_allclose(got.means, ref.srm_slow_means(img, want), rtol=0, atol=1e-12)
        assert got.n_regions == want.max() + 1


def test_srm_tie_order_matters_and_each_matches(rng: np.random.Generator) -> None:
    differ = 0
    for k in range(60):
        img = tie_image(rng, 9, 11, 1)
        q = (1.0, 5.0, 25.0, 100.0)[k % 4]
        kw = {"factor": 0.1, "strict": True, "log_delta": "reference"}
        f = cr.srm(img, q, tie_order="fiji", **kw).labels
        n = cr.srm(img, q, tie_order="nielsen", **kw).labels
        np.testing.assert_array_equal(f, ref.srm_slow(img, q, tie_order="fiji", **kw))
        np.testing.assert_array_equal(n, ref.srm_slow(img, q, tie_order="nielsen", **kw))
        differ += not np.array_equal(f, n)
    assert differ > 0  # the test images do exercise the tie order


def test_srm_rgb_on_a_real_photo_matches_slow_transcription(skimage_photo_dir) -> None:
    img = chromaseg.io.imread(skimage_photo_dir / "astronaut.png")[100:148:, 180:240]
    for kw in (VARIANTS["paper"], VARIANTS["nielsen"]):
        got = cr.srm(img, 32, **kw)
        want = ref.srm_slow(img, 32, **ref_kwargs(kw, img.shape[0] * img.shape[1]))
        np.testing.assert_array_equal(got.labels, want)
        assert 1 < got.n_regions < img.shape[0] * img.shape[1]


def _dpm(grey: np.ndarray, q: float) -> np.ndarray:
    dpm_srm = pytest.importorskip("dpm_srm")
    s = dpm_srm.SRM2D_u8(np.ascontiguousarray(grey), float(q))
    s.segment()
    return np.asarray(s.get_result())


def assert_matches_dpm(grey: np.ndarray, q: float) -> cr.SRMResult:
    """Our Fiji-semantics partition against dpm-srm's truncated mean image.

    dpm-srm returns each region's running double mean truncated to uint8;
    a mean that is exactly an integer m may come back as m - 1 (drift)."""
    seg = cr.srm(grey, q, **cr.FIJI)
    theirs = _dpm(grey, q).astype(np.int64)
    mean = seg.means[seg.labels, 0]
    ours = np.floor(mean).astype(np.int64)
    near_int = np.abs(mean - np.round(mean)) < 1e-9
    ok = (theirs == ours) | (near_int & (theirs == ours - 1))
    assert ok.all(), f"{(~ok).sum()} pixels differ"
    return seg


@pytest.mark.parametrize("q", [5.0, 25.0, 100.0])
def test_srm_grey_matches_dpm_srm_partition(rng: np.random.Generator, q: float) -> None:
    for _ in range(10):
        h, w = (int(v) for v in rng.integers(12, 60, 2))
        grey = blocks_image(rng, h, w)[..., 0]
        seg = assert_matches_dpm(grey, q)
        # Distinct truncated means on these images: the value image's
        # connected components are dpm-srm's regions.
        theirs = cc_label(_dpm(grey, q).astype(np.int64), connectivity=1, background=-1)
        assert same_partition(seg.labels, theirs)


def test_srm_grey_ties_match_dpm_srm(rng: np.random.Generator) -> None:
    for _ in range(60):
        h, w = (int(v) for v in rng.integers(4, 20, 2))
        grey = tie_image(rng, h, w, 1)[..., 0]
        assert_matches_dpm(grey, float(rng.choice([1.0, 5.0, 25.0, 300.0])))


def test_srm_grey_photo_matches_dpm_srm(skimage_photo_dir) -> None:
    grey = chromaseg.io.imread(skimage_photo_dir / "camera.png", mode="gray")
    for q in (25.0, 100.0):
        assert_matches_dpm(grey, q)


def test_srm_constant_and_two_halves() -> None:
    for shape in [(1, 1), (1, 7), (7, 1), (13, 17)]:
        for value in (0, 77, 255):
            seg = cr.srm(np.full(shape + (3,), value, np.uint8))
            assert seg.n_regions == 1 and (seg.labels == 0).all()
            np.testing.assert_array_equal(seg.means, [[value] * 3])
    img = np.zeros((20, 30, 3), np.uint8)
    img[:, 15:] = 255
    for kw in VARIANTS.values():
        seg = cr.srm(img, 32, **kw)
        assert seg.n_regions == 2
        assert (seg.labels[:, :15] == 0).all() and (seg.labels[:, 15:] == 1).all()


def test_srm_q_monotone_smoke(rng: np.random.Generator, skimage_photo_dir) -> None:
    img = chromaseg.io.imread(skimage_photo_dir / "coffee.png")[::4, ::4]
    counts = [cr.srm(img, q).n_regions for q in (2, 8, 32, 128, 512)]
    assert counts == sorted(counts) and counts[0] < counts[-1]


def test_srm_labels_raster_order_and_more_than_65536_regions() -> None:
    # No two 4-neighbours are equal and the bound is tiny: every pixel stays alone.
    r, c = np.mgrid[0:300, 0:300]
    img = ((3 * r + 7 * c) % 256).astype(np.uint8)
    seg = cr.srm(img, 1e12, strict=True)
    assert seg.n_regions == 90000
    np.testing.assert_array_equal(seg.labels.ravel(), np.arange(90000, dtype=np.uint32))
    seg = cr.srm(np.dstack([img, img[::-1], img.T]), 1e12)
    assert seg.n_regions == 90000 and raster_order(seg.labels)


def test_srm_dtypes_levels_and_float_quantisation(rng: np.random.Generator) -> None:
    img8 = tie_image(rng, 12, 14, 3)
    base = cr.srm(img8, 16).labels
    # The same levels given as uint16 / int64 with levels=256 give the same partition.
    np.testing.assert_array_equal(cr.srm(img8.astype(np.uint16), 16, levels=256).labels, base)
    np.testing.assert_array_equal(cr.srm(img8.astype(np.int64), 16).labels, base)
    # Floats on [0, 255] with data_range are quantised exactly.
    np.testing.assert_array_equal(cr.srm(img8.astype(np.float32), 16, data_range=(0, 255)).labels, base)
    # Floats in [0, 1] by default.
    np.testing.assert_array_equal(cr.srm(img8 / 255.0, 16).labels, base)
    # uint16 uses g = 65536 by default: same as the slow transcription with levels=65536.
    img16 = (rng.integers(0, 4, (10, 12, 3)) * 20000).astype(np.uint16)
    np.testing.assert_array_equal(cr.srm(img16, 8).labels, ref.srm_slow(img16, 8, levels=65536))
    # channel_axis
    np.testing.assert_array_equal(cr.srm(np.moveaxis(img8, -1, 0), 16, channel_axis=0).labels, base)


def test_quantize_matches_numpy(rng: np.random.Generator) -> None:
    x = rng.uniform(-10, 300, (9, 11, 3))
    got = cr.quantize(x, 256, data_range=(0, 255))
    want = np.floor(np.clip(x, 0, 255) + 0.5).astype(np.uint16)
    np.testing.assert_array_equal(got, want)
    got = cr.quantize(x[..., 0] / 300, 16)
    np.testing.assert_array_equal(got[..., 0], np.floor(np.clip(x[..., 0] / 300, 0, 1) * 15 + 0.5))


def test_srm_threads_do_not_change_the_result(skimage_photo_dir) -> None:
    img = chromaseg.io.imread(skimage_photo_dir / "coffee.png")
    out = []
    for n in (1, 2, 3):
        chromaseg.set_num_threads(n)
        out.append(cr.srm(img, 32))
    chromaseg.set_num_threads(None)
    for o in out[1:]:
        np.testing.assert_array_equal(o.labels, out[0].labels)
        np.testing.assert_array_equal(o.means, out[0].means)


def test_srm_mean_image() -> None:
    img = np.zeros((2, 4, 3), np.uint8)
    img[:, 2:] = (200, 100, 50)
    seg = cr.srm(img)
    np.testing.assert_array_equal(seg.mean_image(), img.astype(np.float64))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"q": 0}, "q"),
        ({"q": -1}, "q"),
        ({"q": float("nan")}, "q"),
        ({"factor": 0}, "factor"),
        ({"levels": 1}, "levels"),
        ({"levels": 65537}, "levels"),
        ({"levels": 100}, "levels"),  # samples >= levels
        ({"log_delta": "nope"}, "log_delta"),
        ({"tie_order": "random"}, "tie_order"),
        ({"small_regions": "x", "min_size": 3}, "small_regions"),
        ({"min_size": -1}, "min_size"),
        ({"min_size": 1.5}, "min_size"),
        ({"data_range": (0, 1)}, "data_range"),
    ],
)
def test_srm_bad_parameters(kwargs: dict, message: str) -> None:
    img = np.arange(60, dtype=np.uint8).reshape(4, 5, 3) * 4
    with pytest.raises(InvalidInputError, match=message):
        cr.srm(img, **kwargs)


def test_srm_bad_images() -> None:
    with pytest.raises(InvalidInputError, match="shape"):
        cr.srm(np.zeros(5, np.uint8))
    with pytest.raises(InvalidDtypeError, match="dtype"):
        cr.srm(np.zeros((3, 3), bool))
    with pytest.raises(InvalidInputError, match="empty"):
        cr.srm(np.zeros((0, 3, 3), np.uint8))
    with pytest.raises(InvalidInputError, match="channel"):
        cr.srm(np.zeros((3, 3, 17), np.uint8))
    with pytest.raises(InvalidInputError, match="finite"):
        cr.srm(np.full((3, 3), np.nan))
    with pytest.raises(InvalidInputError, match=r"\[0, 255\]"):
        cr.srm(np.full((3, 3), -1, np.int32))


# ---------------------------------------------------- region adjacency graph


def check_graph(labels: np.ndarray, image: np.ndarray | None = None) -> cr.RegionGraph:
    g = cr.region_graph(labels, image)
    want = ref.region_graph_slow(labels, image)
    np.testing.assert_array_equal(g.area, want["area"])
    np.testing.assert_array_equal(g.bbox, want["bbox"])
    np.testing.assert_allclose(g.centroid, want["centroid"], rtol=1e-12)
    np.testing.assert_array_equal(g.perimeter, want["perimeter"])
    np.testing.assert_array_equal(g.border_length, want["border_length"])
    got_edges = {(int(a), int(b)): int(n) for (a, b), n in zip(g.edges, g.edge_length)}
    assert got_edges == want["edges"]
    assert np.all(g.edges[:, 0] < g.edges[:, 1])
    assert np.array_equal(g.edges, np.unique(g.edges, axis=0))  # sorted
    if image is not None:
        np.testing.assert_allclose(g.mean, want["mean"], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(g.var, want["var"], rtol=1e-9, atol=1e-9)
    return g


def test_region_graph_random_labels(rng: np.random.Generator) -> None:
    for _ in range(40):
        h, w = (int(v) for v in rng.integers(1, 25, 2))
        labels = rng.integers(0, int(rng.integers(1, 8)), (h, w))
        labels[labels == 2] = 9  # gaps
        for image in (None, rng.integers(0, 256, (h, w, 3)).astype(np.uint8), rng.random((h, w, 2))):
            check_graph(labels, image)


def test_region_graph_on_srm_labels_with_uint16_and_float32(skimage_photo_dir) -> None:
    img = chromaseg.io.imread(skimage_photo_dir / "astronaut.png")[::8, ::8]
    labels = cr.srm(img, 16).labels
    check_graph(labels, img)
    check_graph(labels, img.astype(np.uint16) * 257)
    check_graph(labels, img.astype(np.float32) / 255)


def test_region_graph_against_regionprops(skimage_photo_dir) -> None:
    img = chromaseg.io.imread(skimage_photo_dir / "coffee.png")
    labels = cr.srm(img, 32).labels
    g = cr.region_graph(labels, img)
    for p in regionprops(labels.astype(np.int64) + 1, intensity_image=img):
        r = p.label - 1
        assert g.area[r] == p.area
        assert tuple(g.bbox[r]) == p.bbox
        np.testing.assert_allclose(g.centroid[r], p.centroid, rtol=1e-12)
        np.testing.assert_allclose(g.mean[r], p.intensity_mean, rtol=1e-12)
    # Every pixel side is counted once as an edge or twice as a border.
    h, w = labels.shape
    assert g.perimeter.sum() == g.border_length.sum() + 2 * g.edge_length.sum()
    assert g.border_length.sum() == 2 * (h + w)
    # Shared-boundary lengths against numpy.
    right = labels[:, 1:] != labels[:, :-1]
    down = labels[1:] != labels[:-1]
    assert g.edge_length.sum() == right.sum() + down.sum()


def test_region_graph_degenerate() -> None:
    g = check_graph(np.zeros((1, 1), np.int64), np.zeros((1, 1, 3), np.uint8))
    assert g.perimeter.tolist() == [4] and g.border_length.tolist() == [4] and g.n_edges == 0
    assert g.border_ratio.tolist() == [1.0]
    g = check_graph(np.array([[0, 0, 1, 1, 0]]))
    assert g.edges.tolist() == [[0, 1]] and g.edge_length.tolist() == [2]
    check_graph(np.array([[0], [1], [1], [2]]))
    check_graph(np.full((7, 9), 3))  # only label 3: labels 0..2 are empty
    g = cr.region_graph(np.zeros((2, 2), int), n_regions=5)
    assert g.n_regions == 5 and g.area.tolist() == [4, 0, 0, 0, 0]
    assert g.bbox[1:].tolist() == [[0, 0, 0, 0]] * 4 and g.border_ratio[1:].tolist() == [0.0] * 4


def test_region_graph_many_regions() -> None:
    labels = np.arange(300 * 300).reshape(300, 300)
    g = cr.region_graph(labels)
    assert g.n_regions == 90000 and (g.area == 1).all()
    assert g.n_edges == 2 * 300 * 299
    corner = g.perimeter[0], g.border_length[0]
    assert corner == (4, 2)


def test_region_graph_threads(skimage_photo_dir) -> None:
    img = chromaseg.io.imread(skimage_photo_dir / "coffee.png").astype(np.float32) / 255
    labels = cr.srm(img, 32).labels
    out = []
    for n in (1, 2, 4):
        chromaseg.set_num_threads(n)
        out.append(cr.region_graph(labels, img))
    chromaseg.set_num_threads(None)
    for g in out[1:]:
        for f in ("area", "mean", "var", "edges", "edge_length", "perimeter", "centroid"):
            np.testing.assert_array_equal(getattr(g, f), getattr(out[0], f))


def test_region_graph_bad_input() -> None:
    with pytest.raises(InvalidInputError, match=">= 0"):
        cr.region_graph(np.array([[0, -1]]))
    with pytest.raises(InvalidDtypeError):
        cr.region_graph(np.array([[0.0, 1.0]]))
    with pytest.raises(InvalidInputError, match="match"):
        cr.region_graph(np.zeros((2, 2), int), np.zeros((3, 2)))
    with pytest.raises(InvalidInputError, match="n_regions"):
        cr.region_graph(np.array([[0, 4]]), n_regions=3)
    with pytest.raises(InvalidInputError, match="finite"):
        cr.region_graph(np.zeros((2, 2), int), np.full((2, 2), np.inf))


# ------------------------------------------------------ merging on the graph


def merge_similar_slow(labels: np.ndarray, image: np.ndarray, threshold: float, min_area: int) -> np.ndarray:
    """Greedy hierarchical merging, recomputing everything from pixels."""
    lab = labels.copy().astype(np.int64)
    img = image.reshape(lab.shape + (-1,)).astype(np.float64)

    def stats() -> tuple[dict, dict, set]:
        means = {int(r): img[lab == r].mean(axis=0) for r in np.unique(lab)}
        areas = {int(r): int((lab == r).sum()) for r in np.unique(lab)}
        pairs = set()
        for a, b in ((lab[:, 1:], lab[:, :-1]), (lab[1:], lab[:-1])):
            m = a != b
            for x, y in zip(a[m], b[m]):
                pairs.add((min(int(x), int(y)), max(int(x), int(y))))
        return means, areas, pairs

    while True:
        means, areas, pairs = stats()
        if not pairs:
            break
        d, a, b = min((float(np.linalg.norm(means[a] - means[b])), a, b) for a, b in pairs)
        if d > threshold:
            break
        lab[lab == b] = a
    while min_area > 1:
        means, areas, pairs = stats()
        small = sorted((areas[r], r) for r in areas if areas[r] < min_area and any(r in p for p in pairs))
        if not small:
            break
        _, r = small[0]
        nbrs = [b if a == r else a for a, b in pairs if r in (a, b)]
        _, x = min((float(np.linalg.norm(means[r] - means[x])), x) for x in nbrs)
        lo, hi = min(r, x), max(r, x)
        lab[lab == hi] = lo
    return lab


def test_merge_similar_matches_slow(rng: np.random.Generator) -> None:
    for _ in range(25):
        h, w = (int(v) for v in rng.integers(3, 12, 2))
        labels = np.arange(h * w).reshape(h, w) // int(rng.integers(1, 4))
        image = rng.integers(0, 256, (h, w, 3)).astype(np.uint8)
        # Coarse levels: equal distances occur, so the tie rule (smaller labels first) is exercised.
        image = (image // 32 * 32).astype(np.uint8)
        g = cr.region_graph(labels, image)
        thr = float(rng.choice([-1.0, 20.0, 60.0, 150.0]))
        min_area = int(rng.choice([0, 3, 8]))
        got = g.merge_similar(thr, min_area=min_area)
        want = merge_similar_slow(labels, image, thr, min_area)
        assert same_partition(got, want)
        assert raster_order(got)


def test_merge_regions_and_predicate() -> None:
    labels = np.array([[0, 1, 2], [3, 3, 2]])
    new, mapping = cr.merge_regions(labels, [(1, 2)], return_mapping=True)
    np.testing.assert_array_equal(new, [[0, 1, 1], [2, 2, 1]])
    np.testing.assert_array_equal(mapping, [0, 1, 1, 2])
    g = cr.region_graph(labels, np.array([[10, 200, 205], [12, 12, 205]], np.uint8))
    # A predicate on the edge arrays: merge the pairs whose means are close.
    close = np.abs(g.mean[g.edges[:, 0], 0] - g.mean[g.edges[:, 1], 0]) < 10
    np.testing.assert_array_equal(g.merge(close), [[0, 1, 1], [0, 0, 1]])
    np.testing.assert_array_equal(cr.merge_regions(labels, np.zeros((0, 2), int)), labels)
    # Gaps: labels without pixels are numbered last.
    new, mapping = cr.merge_regions(np.array([[5, 0]]), [], return_mapping=True)
    np.testing.assert_array_equal(new, [[0, 1]])
    np.testing.assert_array_equal(mapping, [1, 2, 3, 4, 5, 0])
    with pytest.raises(InvalidInputError, match="pair"):
        cr.merge_regions(labels, [(0, 9)])
    with pytest.raises(InvalidInputError, match="means"):
        cr.region_graph(labels).merge_similar(5.0)
    with pytest.raises(InvalidInputError, match="which"):
        g.merge(np.ones(2, bool))


def test_merge_similar_max_channel_criterion() -> None:
    labels = np.array([[0, 1, 2]])
    img = np.array([[[0, 0], [6, 0], [4, 9]]], np.uint8)
    g = cr.region_graph(labels, img)
    # Euclidean: d(0,1) = 6, d(1,2) = 9.2; max-channel: d(0,1) = 6, d(1,2) = 9.
    np.testing.assert_array_equal(g.merge_similar(9.0), [[0, 0, 1]])
    np.testing.assert_array_equal(g.merge_similar(9.0, criterion="max_channel_difference"), [[0, 0, 0]])


# --------------------------------------------------------------- histograms


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64])
def test_color_histograms_match_slow(rng: np.random.Generator, dtype) -> None:
    for _ in range(15):
        h, w = (int(v) for v in rng.integers(1, 20, 2))
        labels = rng.integers(0, 6, (h, w))
        if dtype in (np.uint8, np.uint16):
            image = rng.integers(0, np.iinfo(dtype).max + 1, (h, w, 3)).astype(dtype)
        else:
            image = rng.random((h, w, 3)).astype(dtype)
            image[0, 0] = 1.0  # the top bin
        mask = rng.random((h, w)) > 0.3
        mask[labels == 1] = False  # a region without valid pixels
        for levels in (1, 2, 5, 16):
            for normalize, sq in ((True, False), (True, True), (False, False), (False, True)):
                got, counts = cr.color_histograms(
                    labels, image, levels, mask=mask, normalize=normalize, sqrt=sq, return_counts=True
                )
                want = ref.color_histograms_slow(labels, image, levels, mask=mask, normalize=normalize, sqrt=sq)
                assert got.dtype == np.float32 and got.shape == want.shape
                np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-7)
                np.testing.assert_array_equal(counts, np.bincount(labels[mask], minlength=got.shape[0]))


def test_color_histograms_against_bincount_on_a_photo(skimage_photo_dir) -> None:
    img = chromaseg.io.imread(skimage_photo_dir / "coffee.png")
    labels = cr.srm(img, 32).labels
    got = cr.color_histograms(labels, img, normalize=False)
    q = img // 16
    joint = (q[..., 0].astype(np.int64) * 16 + q[..., 1]) * 16 + q[..., 2]
    want = np.bincount(labels.ravel().astype(np.int64) * 4096 + joint.ravel(), minlength=labels.max() * 4096 + 4096)
    np.testing.assert_array_equal(got, want.reshape(-1, 4096))
    # Normalised rows sum to 1; sqrt rows are unit vectors.
    s = cr.color_histograms(labels, img, sqrt=True)
    np.testing.assert_allclose((s.astype(np.float64) ** 2).sum(axis=1), 1.0, rtol=1e-5)


def test_sqrt_rows_give_bhattacharyya_as_opencv(skimage_photo_dir) -> None:
    img = chromaseg.io.imread(skimage_photo_dir / "astronaut.png")
    labels = cr.srm(img, 16).labels
    s = cr.color_histograms(labels, img, 8, sqrt=True).astype(np.float64)
    counts = cr.color_histograms(labels, img, 8, normalize=False)
    big = np.argsort(-counts.sum(axis=1))[:6]
    for i in big:
        for j in big:
            d = cv2.compareHist(counts[i], counts[j], cv2.HISTCMP_BHATTACHARYYA)
            assert s[i] @ s[j] == pytest.approx(1 - d * d, abs=1e-5)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.uint32, np.int64])
def test_code_histograms_match_slow(rng: np.random.Generator, dtype) -> None:
    for _ in range(15):
        h, w = (int(v) for v in rng.integers(1, 20, 2))
        labels = rng.integers(0, 5, (h, w))
        labels[labels == 3] = 7
        k = int(rng.integers(1, 4))
        n_bins = int(rng.integers(1, 40))
        codes = rng.integers(0, n_bins, (h, w, k)).astype(dtype)
        mask = rng.random((h, w)) > 0.2
        for normalize, sq in ((True, False), (True, True), (False, False)):
            got = cr.code_histograms(labels, codes, n_bins, mask=mask, normalize=normalize, sqrt=sq)
            want = ref.code_histograms_slow(labels, codes, n_bins, mask=mask, normalize=normalize, sqrt=sq)
            np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-7)
    two_d = cr.code_histograms(np.zeros((2, 2), int), np.array([[0, 1], [1, 1]]), 2, normalize=False)
    np.testing.assert_array_equal(two_d, [[1, 3]])


def test_code_blocks_give_the_mean_of_block_coefficients(rng: np.random.Generator) -> None:
    labels = np.repeat(np.arange(2), 50).reshape(10, 10)
    codes = rng.integers(0, 8, (10, 10, 3))
    s = cr.code_histograms(labels, codes, 8, sqrt=True).astype(np.float64)
    per_block = []
    for k in range(3):
        hk = np.stack([np.bincount(codes[labels == r, k], minlength=8) / 50 for r in range(2)])
        per_block.append(np.sqrt(hk[0] * hk[1]).sum())
    assert s[0] @ s[1] == pytest.approx(np.mean(per_block), rel=1e-6)


def test_histograms_large_regions_and_many_regions(rng: np.random.Generator) -> None:
    # One region far above the per-task piece size, and > 65536 regions.
    img = rng.integers(0, 256, (400, 500, 3)).astype(np.uint8)
    labels = np.zeros((400, 500), np.int64)
    labels[:, 250:] = 1
    got = cr.color_histograms(labels, img, 4, normalize=False)
    q = (img // 64).astype(np.int64)
    joint = (q[..., 0] * 4 + q[..., 1]) * 4 + q[..., 2]
    for r in range(2):
        np.testing.assert_array_equal(got[r], np.bincount(joint[labels == r], minlength=64))
    many = np.arange(300 * 300).reshape(300, 300)
    h = cr.color_histograms(many, img[:300, :300], 2)
    assert h.shape == (90000, 8) and (h.sum(axis=1) == 1).all()
    assert (h.argmax(axis=1) == ((img[:300, :300] // 128).astype(int) @ [4, 2, 1]).ravel()).all()


def test_histograms_threads(skimage_photo_dir) -> None:
    img = chromaseg.io.imread(skimage_photo_dir / "coffee.png")
    labels = cr.srm(img, 32).labels
    out = []
    for n in (1, 2, 3):
        chromaseg.set_num_threads(n)
        out.append((cr.color_histograms(labels, img, sqrt=True), cr.code_histograms(labels, img // 4, 64)))
    chromaseg.set_num_threads(None)
    for a, b in out[1:]:
        np.testing.assert_array_equal(a, out[0][0])
        np.testing.assert_array_equal(b, out[0][1])


def test_histograms_bad_input() -> None:
    labels = np.zeros((2, 3), int)
    img = np.zeros((2, 3, 3), np.uint8)
    with pytest.raises(InvalidInputError, match="levels"):
        cr.color_histograms(labels, img, 0)
    with pytest.raises(InvalidInputError, match="2\\^24"):
        cr.color_histograms(labels, img, 300)
    with pytest.raises(InvalidInputError, match="match"):
        cr.color_histograms(labels, img[:1])
    with pytest.raises(InvalidInputError, match="mask"):
        cr.color_histograms(labels, img, mask=np.ones((3, 2), bool))
    with pytest.raises(InvalidInputError, match=r"\[0, 1\]"):
        cr.color_histograms(labels, np.full((2, 3, 3), 1.5))
    with pytest.raises(InvalidDtypeError):
        cr.color_histograms(labels, img.astype(np.int32))
    with pytest.raises(InvalidInputError, match="n_bins"):
        cr.code_histograms(labels, np.full((2, 3), 5, np.uint8), 5)
    with pytest.raises(InvalidInputError, match="n_bins"):
        cr.code_histograms(labels, np.full((2, 3), 5), 5)
    with pytest.raises(InvalidInputError, match=">= 0"):
        cr.code_histograms(labels, np.full((2, 3), -1), 5)
    with pytest.raises(InvalidDtypeError):
        cr.code_histograms(labels, np.zeros((2, 3)), 5)
    with pytest.raises(InvalidInputError, match="n_regions"):
        cr.color_histograms(np.array([[0, 3]]), np.zeros((1, 2, 3), np.uint8), n_regions=2)


def test_histograms_sparse_path_with_large_and_many_regions(rng: np.random.Generator) -> None:
    # Above 2^22 bins in all the kernel groups pixels by region instead of
    # counting densely; a region above the per-task piece size is split.
    img = rng.integers(0, 256, (300, 300, 3)).astype(np.uint8)
    labels = np.zeros((300, 300), np.int64)
    labels[:, 150:] = np.arange(300 * 150).reshape(300, 150) // 40 + 1
    mask = rng.random((300, 300)) > 0.1
    got, counts = cr.color_histograms(labels, img, 16, mask=mask, sqrt=True, return_counts=True)
    assert got.shape[0] * got.shape[1] > 2**22
    q = (img // 16).astype(np.int64)
    joint = (q[..., 0] * 16 + q[..., 1]) * 16 + q[..., 2]
    want = np.bincount((labels * 4096 + joint)[mask], minlength=got.size).reshape(got.shape)
    np.testing.assert_array_equal(counts, want.sum(axis=1))
    np.testing.assert_allclose(got, np.sqrt(want / want.sum(axis=1, keepdims=True)), rtol=1e-6)
    labels[:, 150:] = np.arange(300 * 150).reshape(300, 150) // 8 + 1
    got = cr.code_histograms(labels, img, 256, mask=mask, normalize=False)
    assert got.shape[0] * got.shape[1] > 2**22
    for k in range(3):
        want = np.bincount((labels * 256 + img[..., k])[mask], minlength=got.shape[0] * 256)
        np.testing.assert_array_equal(got[:, k * 256 : (k + 1) * 256], want.reshape(-1, 256))


def test_srm_strict_comparison_at_equality() -> None:
    # Two pixels 0 and 1 with g = 2 levels: d^2 = 1. Choose `factor` so that
    # the bound, computed in the kernel's order, is exactly 1.0.
    import math

    n, g, q = 2, 2.0, 1.0
    log_delta = math.log(6.0 * n * n)

    def bound(factor: float) -> float:
        b2 = factor * g * g / (2.0 * q) / 1.0 * (1.0 * math.log(2.0) + log_delta)
        return b2 + b2

    factor = 1.0 / bound(1.0)
    for _ in range(64):
        if bound(factor) == 1.0:
            break
        factor = math.nextafter(factor, math.inf if bound(factor) < 1.0 else 0.0)
    assert bound(factor) == 1.0
    img = np.array([[0, 1]], np.uint8)
    assert cr.srm(img, q, levels=2, factor=factor).n_regions == 1  # 1 <= 1
    assert cr.srm(img, q, levels=2, factor=factor, strict=True).n_regions == 2  # not 1 < 1
    assert cr.srm(img, q, levels=2, factor=math.nextafter(factor, 0.0)).n_regions == 2


def test_srm_from_many_python_threads_at_once(rng: np.random.Generator) -> None:
    # Each calling thread keeps its own SRM workspace: concurrent calls on
    # images of different sizes must not interfere.
    imgs = [tie_image(rng, 40 + 7 * i, 50 - 3 * i, 3) for i in range(6)]
    expected = [cr.srm(im, 8.0).labels for im in imgs]
    results = run_concurrently(lambda k: [cr.srm(imgs[(k + j) % 6], 8.0).labels for j in range(12)], 12)
    for k, outs in results.items():
        for j, out in enumerate(outs):  # type: ignore[arg-type]
            np.testing.assert_array_equal(out, expected[(k + j) % 6])


def test_srm_releases_the_interpreter(rng: np.random.Generator) -> None:
    img = rng.integers(0, 256, size=(1200, 1200, 3)).astype(np.uint8)
    assert ticks_during(lambda: cr.srm(img, 32)) > 100


def test_strided_read_only_and_big_endian_inputs(rng: np.random.Generator) -> None:
    img = tie_image(rng, 30, 40, 3)
    base = cr.srm(img, 8.0).labels
    strided = np.zeros((30, 80, 3), np.uint8)
    strided[:, ::2] = img
    np.testing.assert_array_equal(cr.srm(strided[:, ::2], 8.0).labels, base)
    ro = img.copy()
    ro.flags.writeable = False
    np.testing.assert_array_equal(cr.srm(ro, 8.0).labels, base)
    np.testing.assert_array_equal(cr.srm(img.astype(">u2"), 8.0, levels=256).labels, base)
    g = cr.region_graph(base.astype(">i8")[:, ::-1], img[:, ::-1].astype(">f8"))
    want = ref.region_graph_slow(base[:, ::-1], img[:, ::-1].astype(np.float64))
    np.testing.assert_array_equal(g.area, want["area"])
    np.testing.assert_allclose(g.mean, want["mean"], rtol=1e-12)
    h = cr.color_histograms(base[::-1], img[::-1], 4)
    np.testing.assert_allclose(h, ref.color_histograms_slow(base[::-1], img[::-1], 4), rtol=1e-6)


def test_histograms_all_false_mask_gives_zero_rows() -> None:
    labels = np.array([[0, 1], [1, 1]])
    img = np.full((2, 2, 3), 200, np.uint8)
    h, counts = cr.color_histograms(labels, img, 4, mask=np.zeros((2, 2), bool), return_counts=True)
    assert h.shape == (2, 64) and not h.any() and counts.tolist() == [0, 0]
