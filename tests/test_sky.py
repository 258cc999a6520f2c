"""chromaseg.sky: descriptors, Bhattacharyya, MSRC / KNN, databases and the classifier."""

from __future__ import annotations

import json
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from chromaseg import DatabaseError, InvalidInputError, color, sky
from chromaseg.cli import main as cli_main
from chromaseg.io import imwrite

sys.path.insert(0, str(Path(__file__).resolve().parent))

# --------------------------------------------------------------- synthetic scenes


def scene(seed: int, h: int = 48, w: int = 48, *, sky_rows: int | None = None, lens: bool = False):
    """An upward view: blue sky with a white cloud above a dark, textured
    building with bright windows; the truth mask; optionally a black lens
    surround."""
    rng = np.random.default_rng(seed)
    img = np.empty((h, w, 3), np.float64)
    cut = h // 2 + int(rng.integers(-4, 5)) if sky_rows is None else sky_rows
    img[:cut] = (95, 150, 225)
    img[cut:] = (70, 60, 55)
    cy, cx = int(rng.integers(4, max(5, cut - 4))) if cut > 8 else 0, int(rng.integers(8, w - 8))
    yy, xx = np.mgrid[:h, :w]
    cloud = ((yy - cy) ** 2 + (xx - cx) ** 2 < 25) & (yy < cut)
    img[cloud] = (235, 238, 242)
    win = (yy >= cut + 3) & (yy % 6 < 2) & (xx % 6 < 2)
    img[win] = (180, 170, 140)
    img += rng.normal(0, 4, img.shape)
    truth = yy < cut
    roi = None
    if lens:
        roi = (yy - h / 2 + 0.5) ** 2 + (xx - w / 2 + 0.5) ** 2 <= (min(h, w) / 2 - 1) ** 2
        img[~roi] = 0
        truth = truth & roi
    return np.clip(img, 0, 255).astype(np.uint8), truth, roi


def dataset(n: int, **kw):
    frames = [scene(s, **kw) for s in range(n)]
    return [f[0] for f in frames], [f[1] for f in frames], [f[2] for f in frames]


# --------------------------------------------------------------- descriptor names


def test_the_63_descriptors() -> None:
    assert len(sky.COLOR_DESCRIPTORS) == 22 and len(sky.TEXTURE_DESCRIPTORS) == 10
    assert len(sky.HYBRID_DESCRIPTORS) == 31 and len(sky.DESCRIPTORS) == 63
    assert len(set(sky.DESCRIPTORS)) == 63
    assert set(sky.COLOR_DESCRIPTORS[1:]) == set(color.INVARIANTS)
    assert set(sky.INVARIANT_RANGES) == set(sky.COLOR_DESCRIPTORS)
    for name, rng in sky.INVARIANT_RANGES.items():
        assert len(rng) == (3 if name == "rgb" else color.INVARIANT_CHANNELS[name])
        assert all(lo < hi for lo, hi in rng)
    assert sky.descriptor_info("RGB+LBP").parts == ("rgb", "lbp")
    assert sky.descriptor_info("affine").kind == "color"
    assert sky.descriptor_info("sdh").kind == "texture"
    with pytest.raises(InvalidInputError, match="unknown name"):
        sky.descriptor_info("rgb+rgb")
    with pytest.raises(InvalidInputError):
        sky.descriptor_info(3)  # type: ignore[arg-type]


# ----------------------------------------------------------------------- lens ROI


@pytest.mark.parametrize("surround", [0, 255])
def test_lens_roi_finds_the_circle(surround: int) -> None:
    h, w, r = 101, 121, 45.0
    yy, xx = np.mgrid[:h, :w]
    disc = (yy - 50) ** 2 + (xx - 62) ** 2 <= r * r
    rng = np.random.default_rng(0)
    img = rng.integers(20, 200, (h, w, 3)).astype(np.uint8)
    img[~disc] = surround
    roi = sky.lens_roi(img, margin=0)
    iou = (roi & disc).sum() / (roi | disc).sum()
    assert iou > 0.98
    shrunk = sky.lens_roi(img, margin=3)
    assert shrunk.sum() < roi.sum() and not (shrunk & ~roi).any()
    # Float and uint16 versions of the same frame give the same circle.
    np.testing.assert_array_equal(sky.lens_roi(img.astype(np.float64) / 255, margin=0), roi)
    np.testing.assert_array_equal(sky.lens_roi(img.astype(np.uint16) * 257, margin=0), roi)


def test_lens_roi_of_an_ordinary_image_is_everything() -> None:
    img = np.random.default_rng(1).integers(0, 256, (40, 50, 3)).astype(np.uint8)
    assert sky.lens_roi(img).all()
    assert sky.lens_roi(np.zeros((3, 3, 3), np.uint8)).all()
    assert sky.lens_roi(np.zeros((30, 30, 3), np.uint8)).all()  # no foreground at all
    with pytest.raises(InvalidInputError, match="margin"):
        sky.lens_roi(img, margin=-1)


# ------------------------------------------------------- simplification and SRM


def _numpy_invariant(img: np.ndarray, name: str, roi: np.ndarray) -> np.ndarray:
    """The invariants' definitions (color.invariant's table), in float64 on the 8-bit scale."""
    x = img.astype(np.float64)
    r, g, b = x[..., 0], x[..., 1], x[..., 2]
    if name == "affine":
        return (x - x[roi].mean(axis=0)) / x[roi].std(axis=0)
    if name == "greyworld":
        return x / x[roi].mean(axis=0)
    if name == "o1o2":
        return np.stack([(r - g) / np.sqrt(2), (r + g - 2 * b) / np.sqrt(6)], axis=-1)
    assert name == "c1c2c3"
    return np.stack([np.arctan2(r, np.maximum(g, b)), np.arctan2(g, np.maximum(r, b)),
                     np.arctan2(b, np.maximum(r, g))], axis=-1)


def _numpy_et(v: np.ndarray, roi: np.ndarray) -> np.ndarray:
    """Eq. 1: exp((I - I_min) / xi) - 1 with xi = (I_max - I_min) / ln 256,
    extremes over the ROI, values outside clipped to them."""
    lo, hi = v[roi].min(axis=0), v[roi].max(axis=0)
    xi = (hi - lo) / np.log(256.0)
    out: np.ndarray = np.exp((np.clip(v, lo, hi) - lo) / xi) - 1.0
    return out


@pytest.mark.parametrize("name", ["affine", "greyworld", "o1o2", "c1c2c3"])
def test_simplify_is_the_invariant_then_the_et_inside_the_roi(name: str) -> None:
    img, _, roi = scene(2, lens=True)
    assert roi is not None
    ref = _numpy_et(_numpy_invariant(img, name, roi), roi)
    got = sky.simplify(img, name, roi=roi)
    # float32 invariants (relative 1.2e-7) through the ET's largest slope,
    # 256 ln 256 / range, and the float32 exponential: measured <= 4.2e-4.
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-3)
    assert got[roi].min() == 0.0 and got[roi].max() == pytest.approx(255.0, abs=1e-3)
    # Changing pixels outside the ROI changes nothing inside it.
    other = img.copy()
    other[~roi] = 255
    np.testing.assert_array_equal(sky.simplify(other, name, roi=roi)[roi], got[roi])
    raw = sky.simplify(img, name, roi=roi, transform=None)
    np.testing.assert_allclose(raw, _numpy_invariant(img, name, roi), rtol=2.5e-7, atol=1e-6)


def test_simplify_rgb_and_bad_arguments() -> None:
    img, _, _ = scene(0)
    np.testing.assert_array_equal(sky.simplify(img, None, transform=None), img.astype(np.float32))
    np.testing.assert_allclose(sky.simplify(img.astype(np.float64) / 255, "rgb", transform=None), img, atol=1e-4)
    with pytest.raises(InvalidInputError, match="transform"):
        sky.simplify(img, transform="log")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="roi"):
        sky.simplify(img, roi=np.zeros(img.shape[:2], bool))
    with pytest.raises(InvalidInputError, match="roi"):
        sky.simplify(img, roi="lens")


def _quantised(s: np.ndarray) -> np.ndarray:
    """SRM's input: round(v / 255 * 255) over the ET's range (0, 255)."""
    return np.clip(np.floor(s.astype(np.float64) + 0.5), 0, 255).astype(np.int64)


def test_segment_is_srm_of_the_simplified_image() -> None:
    import reference_regions as ref

    img, _, roi = scene(4, lens=True)
    s = sky.simplify(img, roi=roi)  # checked against numpy above
    got = sky.segment(img, roi=roi)
    # The slow transcription of SRM (spec A.1-A.3) with the paper's ln(6 n^2).
    np.testing.assert_array_equal(got.labels, ref.srm_slow(_quantised(s), 32.0))
    fine = sky.segment(img, roi=roi, q=512)
    merged = sky.segment(img, roi=roi, q=512, min_size=30)
    np.testing.assert_array_equal(merged.labels, ref.srm_slow(_quantised(s), 512.0, min_size=30, small_pass="sorted"))
    sizes = np.bincount(merged.labels.ravel())
    assert sizes[sizes > 0].min() >= 30 and merged.n_regions < fine.n_regions


# ----------------------------------------------------------- region descriptors


def _numpy_color_hist(values: np.ndarray, ranges, labels, roi, levels: int) -> np.ndarray:
    """Joint histogram of each region from the definition (eqs. 2-4).

    uint8 RGB: bin ``v * levels // 256``. Invariants: the float32 values
    scaled to [0, 1] over their range in float32 (as the descriptor stage
    does, so that no value moves across a bin edge), then
    ``min(floor(x * levels), levels - 1)``."""
    c = values.shape[2]
    q = np.zeros(values.shape[:2], np.int64)
    for k in range(c):
        if values.dtype == np.uint8:
            b = values[:, :, k].astype(np.int64) * levels // 256
        else:
            lo, hi = np.float32(ranges[k][0]), np.float32(ranges[k][1])
            x = np.clip((values[:, :, k].astype(np.float32) - lo) / np.float32(hi - lo), 0, 1)
            b = np.minimum(np.floor(x.astype(np.float64) * levels), levels - 1).astype(np.int64)
        q = q * levels + b
    n = labels.max() + 1
    out = np.zeros((n, levels**c))
    for r in range(n):
        sel = (labels == r) & (True if roi is None else roi)
        if sel.any():
            h = np.bincount(q[sel], minlength=levels**c).astype(np.float64)
            out[r] = np.sqrt(h / h.sum())
    return out


@pytest.mark.parametrize("name", ["rgb", "affine", "o1o2", "hsl", "crcgcb"])
def test_color_descriptors_match_a_numpy_transcription(name: str) -> None:
    img, _, roi = scene(7, lens=True)
    labels = sky.segment(img, roi=roi).labels
    d = sky.region_descriptors(img, labels, name, roi=roi, levels=8)
    # The invariant's values are this stage's input (their own references are
    # in test_invariants.py); the quantisation and counting are transcribed.
    vals = img if name == "rgb" else color.invariant(img, name, roi)
    ref = _numpy_color_hist(vals, sky.INVARIANT_RANGES[name], labels, roi, 8)
    # float32 square roots of exact ratios: one float32 ulp near 1.
    np.testing.assert_allclose(d.hist, ref, rtol=0, atol=1.2e-7)
    assert (ref > 0).sum() > 2 * labels.max()  # not trivially one bin per region
    cnt = np.bincount(labels[roi], minlength=labels.max() + 1)
    np.testing.assert_array_equal(d.counts, cnt)


def test_hybrid_is_the_mean_of_its_parts_coefficients() -> None:
    img, _, _ = scene(3)
    labels = sky.segment(img).labels
    a = _numpy_color_hist(img, sky.INVARIANT_RANGES["rgb"], labels, None, 16)
    b = _numpy_color_hist(color.invariant(img, "greyworld"), sky.INVARIANT_RANGES["greyworld"], labels, None, 16)
    hy = sky.region_descriptors(img, labels, "rgb+greyworld")
    # Eq. 5 with equal weights: the two blocks side by side, each scaled by 1/sqrt(2).
    np.testing.assert_allclose(hy.hist, np.concatenate([a, b], axis=1) / np.sqrt(2), rtol=0, atol=1.2e-7)
    np.testing.assert_allclose(hy.hist @ hy.hist.T, 0.5 * (a @ a.T + b @ b.T), atol=1e-6)


def test_region_descriptors_accept_every_dtype() -> None:
    img, _, _ = scene(5)
    labels = sky.segment(img).labels
    ref = sky.region_descriptors(img, labels, "rgb").hist
    np.testing.assert_allclose(sky.region_descriptors(img.astype(np.float64) / 255, labels).hist, ref, atol=1e-6)
    np.testing.assert_allclose(sky.region_descriptors(img.astype(np.uint16) * 257, labels).hist, ref, atol=1e-6)
    chw = np.moveaxis(img, -1, 0)
    np.testing.assert_allclose(sky.region_descriptors(chw, labels, channel_axis=0).hist, ref)
    with pytest.raises(InvalidInputError, match="labels"):
        sky.region_descriptors(img, labels[:-1])
    with pytest.raises(InvalidInputError, match="levels"):
        sky.region_descriptors(img, labels, levels=1)
    with pytest.raises(InvalidInputError, match="texture_params"):
        sky.region_descriptors(img, labels, texture_params={"nope": {}})
    bad = img.astype(np.float64) / 255
    bad[0, 0, 0] = np.nan
    with pytest.raises(InvalidInputError):
        sky.region_descriptors(bad, labels)


# ------------------------------------------------------------- classification


def test_bhattacharyya_matches_opencv() -> None:
    cv2 = pytest.importorskip("cv2")
    rng = np.random.default_rng(0)
    h = rng.random((6, 50)) * (rng.random((6, 50)) < 0.3)
    h[:, 0] += 0.01
    p = h / h.sum(axis=1, keepdims=True)
    s = np.sqrt(p).astype(np.float32)
    bc = sky.bhattacharyya(s, s)
    for i in range(6):
        for j in range(6):
            d = cv2.compareHist(p[i].astype(np.float32), p[j].astype(np.float32), cv2.HISTCMP_BHATTACHARYYA)
            assert bc[i, j] == pytest.approx(1 - d * d, abs=2e-5)
    # The sparse path (most bins empty) equals the plain product.
    wide = np.zeros((3, 200), np.float32)
    wide[:, :4] = s[:3, :4]
    other = rng.random((5, 200)).astype(np.float32)
    np.testing.assert_allclose(sky.bhattacharyya(wide, other), np.clip(wide @ other.T, 0, 1), rtol=1e-6)
    with pytest.raises(InvalidInputError):
        sky.bhattacharyya(s, s[:, :10])


def _msrc_brute(s1: np.ndarray, s0: np.ndarray, k: int):
    a = np.array([np.mean(sorted(r, reverse=True)[:k]) for r in s1])
    b = np.array([np.mean(sorted(r, reverse=True)[:k]) for r in s0])
    return a >= b, np.stack([a, b], 1)


@pytest.mark.parametrize("k", [1, 2, 5, 50])
def test_msrc_matches_a_sorting_transcription(k: int) -> None:
    rng = np.random.default_rng(k)
    s1 = rng.random((30, 12)).astype(np.float32)
    s0 = rng.random((30, 20)).astype(np.float32)
    got, sc = sky.msrc(s1, s0, k)
    ref, rsc = _msrc_brute(s1, s0, k)
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_allclose(sc, rsc, rtol=1e-6)
    if k == 1:  # 1-NN
        nn = np.concatenate([s1, s0], 1).argmax(1) < 12
        np.testing.assert_array_equal(got, nn)


def test_msrc_ties_go_to_sky_and_needs_both_classes() -> None:
    out, _ = sky.msrc([[0.5]], [[0.5]], 1)
    assert out[0]
    with pytest.raises(DatabaseError, match="both classes"):
        sky.msrc(np.zeros((2, 0)), np.ones((2, 3)))
    with pytest.raises(InvalidInputError, match="k"):
        sky.msrc([[0.5]], [[0.5]], 0)


@pytest.mark.parametrize("k", [1, 3, 4, 9])
def test_knn_matches_a_sorting_transcription(k: int) -> None:
    rng = np.random.default_rng(10 + k)
    s = rng.random((25, 15)).astype(np.float32)
    y = rng.random(15) < 0.4
    got, sc = sky.knn(s, y, k)
    for i in range(25):
        order = np.argsort(-s[i], kind="stable")[:k]
        n = y[order].sum()
        ws, wo = s[i, order][y[order]].sum(), s[i, order][~y[order]].sum()
        assert got[i] == (2 * n > k or (2 * n == k and ws >= wo))
        assert sc[i, 0] == pytest.approx(n / k)
    with pytest.raises(DatabaseError):
        sky.knn(np.zeros((1, 0)), np.zeros(0, bool))


def test_region_targets_matches_numpy() -> None:
    rng = np.random.default_rng(2)
    labels = rng.integers(0, 12, (30, 30)).astype(np.uint32)
    labels[labels == 11] = 10  # label 11 unused
    m = rng.random((30, 30)) < 0.5
    m[labels == 3] = True  # a pure sky region
    roi = rng.random((30, 30)) < 0.9
    skyl, keep, frac = sky.region_targets(labels, m, roi, purity=0.8, min_pixels=5)
    assert skyl.shape == (11,)  # up to the largest label
    for r in range(11):
        sel = (labels == r) & roi
        n = sel.sum()
        f = m[sel].mean() if n else 0.0
        assert frac[r] == pytest.approx(f)
        assert skyl[r] == (n > 0 and f >= 0.5)
        assert keep[r] == (n >= 5 and max(f, 1 - f) >= 0.8)
    assert keep[3] and skyl[3]
    # At the thresholds: purity 9/10 is kept at 0.9, 7/8 is not; 5 pixels
    # are kept at min_pixels = 5, 4 are not; a 5/10 tie is sky.
    lab = np.repeat(np.arange(5), [10, 8, 5, 4, 10])[None, :]
    m = np.zeros(lab.shape, bool)
    m[0, :9] = True  # region 0: 9 of 10 sky
    m[0, 10:11] = True  # region 1: 1 of 8 sky (7 of 8 other)
    m[0, 18:23] = True  # region 2: 5 of 5 sky
    m[0, 23:27] = True  # region 3: 4 of 4 sky
    m[0, 27:32] = True  # region 4: 5 of 10 sky
    skyl, keep, frac = sky.region_targets(lab, m, purity=0.9, min_pixels=5)
    np.testing.assert_array_equal(skyl, [True, False, True, True, True])
    np.testing.assert_array_equal(keep, [True, False, True, False, False])
    np.testing.assert_allclose(frac, [0.9, 0.125, 1.0, 1.0, 0.5])


# ------------------------------------------------------------------ databases


def _db(n: int = 6, bins: int = 10) -> sky.LearningDatabase:
    rng = np.random.default_rng(0)
    h = np.sqrt(rng.dirichlet(np.ones(bins), n)).astype(np.float32)
    return sky.LearningDatabase("rgb", {"levels": 16}, h, np.arange(n) % 2 == 0, np.arange(n) + 20, np.arange(n) // 2)


def test_database_round_trip_and_append(tmp_path: Path) -> None:
    db = _db()
    db.save(tmp_path / "db.npz")
    back = sky.LearningDatabase.load(tmp_path / "db.npz")
    np.testing.assert_array_equal(back.hist, db.hist)
    np.testing.assert_array_equal(back.sky, db.sky)
    np.testing.assert_array_equal(back.sizes, db.sizes)
    np.testing.assert_array_equal(back.source, db.source)
    assert back.descriptor == "rgb" and back.params == {"levels": 16}
    back.extend(db)
    assert len(back) == 12 and back.n_sky == 6
    with zipfile.ZipFile(tmp_path / "db.npz") as z:
        header = json.loads(np.load(z.open("header.npy")).tobytes())
    assert header["format"] == sky.FORMAT and header["version"] == sky.FORMAT_VERSION
    assert header["descriptor"] == "rgb" and header["n_regions"] == 6 and header["n_bins"] == 10


def test_database_refuses_another_descriptor() -> None:
    db = _db()
    with pytest.raises(DatabaseError, match="descriptor"):
        db.check_compatible("affine", {"levels": 16})
    with pytest.raises(DatabaseError, match="descriptor"):
        db.check_compatible("rgb", {"levels": 8})
    other = sky.LearningDatabase("affine", {"levels": 16}, db.hist, db.sky, db.sizes, db.source)
    with pytest.raises(DatabaseError):
        db.extend(other)
    with pytest.raises(DatabaseError, match="bins"):
        db.add(np.zeros((1, 11), np.float32), [True])


def _rewrite(path: Path, out: Path, *, header=None, drop=None, extra=None) -> None:
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    h = json.loads(arrays["header"].tobytes())
    if header:
        h.update(header)
    arrays["header"] = np.frombuffer(json.dumps(h).encode(), np.uint8)
    for k in drop or ():
        arrays.pop(k)
    arrays.update(extra or {})
    np.savez(out, **arrays)


def test_corrupt_and_foreign_files_raise_database_errors(tmp_path: Path) -> None:
    good = tmp_path / "good.npz"
    _db().save(good)
    raw = good.read_bytes()
    cases = {
        "truncated.npz": raw[: len(raw) // 2],
        "garbage.npz": bytes(range(256)) * 8,
        "empty.npz": b"",
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(DatabaseError):
            sky.LearningDatabase.load(tmp_path / name)
    _rewrite(good, tmp_path / "v9.npz", header={"version": 9})
    with pytest.raises(DatabaseError, match="version"):
        sky.LearningDatabase.load(tmp_path / "v9.npz")
    _rewrite(good, tmp_path / "fmt.npz", header={"format": "other"})
    with pytest.raises(DatabaseError, match="format"):
        sky.LearningDatabase.load(tmp_path / "fmt.npz")
    _rewrite(good, tmp_path / "nosky.npz", drop=["sky"])
    with pytest.raises(DatabaseError, match="sky"):
        sky.LearningDatabase.load(tmp_path / "nosky.npz")
    _rewrite(good, tmp_path / "count.npz", header={"n_regions": 7})
    with pytest.raises(DatabaseError, match="header"):
        sky.LearningDatabase.load(tmp_path / "count.npz")
    # An object array (which only pickle can load) is refused, never unpickled.
    _rewrite(good, tmp_path / "pickle.npz", extra={"evil": np.array([{"a": 1}], dtype=object)})
    with pytest.raises(DatabaseError):
        sky.LearningDatabase.load(tmp_path / "pickle.npz")
    with pytest.raises(FileNotFoundError):
        sky.LearningDatabase.load(tmp_path / "missing.npz")
    # A bare database is not a model.
    with pytest.raises(DatabaseError, match="not a model"):
        sky.SkyClassifier.load(good)


# ----------------------------------------------------------------- classifier


@pytest.mark.parametrize("classifier", ["msrc", "knn"])
def test_classifier_learns_synthetic_sky(classifier: str) -> None:
    imgs, masks, _ = dataset(6)
    clf = sky.SkyClassifier(classifier=classifier, k=3).fit(imgs[:4], masks[:4])
    assert clf.database.n_sky > 0 and clf.database.n_other > 0
    counts = np.zeros((2, 2, 64**3))
    for im, m in zip(imgs[:4], masks[:4]):
        lab = sky.segment(im, q=clf.q, min_size=clf.min_size, scale=clf.scale).labels
        region_sky = (2 * np.bincount(lab.ravel(), weights=m.ravel()) >= np.bincount(lab.ravel()))[lab]
        qq = im.astype(np.int64) >> 2
        b = ((qq[..., 0] * 64 + qq[..., 1]) * 64 + qq[..., 2])
        for c in (0, 1):
            sel = region_sky == bool(c)
            counts[c, 0] += np.bincount(b[sel], minlength=64**3)
            counts[c, 1] += np.bincount(b[sel], weights=m[sel].astype(float), minlength=64**3)
    table = (counts[:, 1] + np.array([[0.0], [2.0]])) / (counts[:, 0] + 2.0)
    for img, m in zip(imgs[4:], masks[4:]):
        pred = clf.predict(img)
        assert pred.dtype == bool and pred.shape == m.shape
        assert (pred == m).mean() >= 0.99  # measured 1.0
        rp = clf.predict_regions(img)
        np.testing.assert_array_equal(rp.mask, rp.sky[rp.labels])
        # predict = the refinement table read at each pixel's colour (64 levels
        # per channel) and its region's class; the table recounted here from
        # the training pixels: (sky + 2c) / (pixels + 2) per region class c.
        q = img.astype(np.int64) >> 2
        bins = (q[..., 0] * 64 + q[..., 1]) * 64 + q[..., 2]
        np.testing.assert_array_equal(pred, table[rp.mask.astype(int), bins] > 0.5)
        assert clf.refine_table is not None
        np.testing.assert_allclose(clf.refine_table, table, rtol=1.2e-7, atol=0)
        plain = sky.SkyClassifier(classifier=classifier, k=3, refine=False).fit(imgs[:4], masks[:4])
        np.testing.assert_array_equal(plain.predict_regions(img).mask, plain.predict(img))
        assert rp.sky.shape == rp.counts.shape == (rp.labels.max() + 1,)
        assert rp.scores.shape == (rp.sky.size, 2) and np.isfinite(rp.scores).all()


def test_classifier_with_a_lens_roi_and_refinement(tmp_path: Path) -> None:
    imgs, masks, rois = dataset(6, lens=True, h=96, w=96)
    clf = sky.SkyClassifier(refine_levels=16, min_region=50).fit(imgs[:4], masks[:4], rois[:4])
    assert clf.refine_table is not None and clf.refine_table.shape == (2, 16**3)
    for img, m, r in zip(imgs[4:], masks[4:], rois[4:]):
        pred = clf.predict(img, r)
        assert not pred[~r].any()
        assert (pred == m)[r].mean() >= 0.99  # measured 1.0
        auto_roi = sky.lens_roi(img)  # the detected circle, 2 px inside the lens
        assert (auto_roi & ~r).sum() < 0.01 * r.sum() and auto_roi.sum() > 0.7 * r.sum()  # a 2-pixel margin on a 47-pixel radius
        auto = clf.predict(img, "auto")
        assert not auto[~auto_roi].any()
        assert (auto == pred)[auto_roi].mean() >= 0.99  # measured 1.0
    clf.save(tmp_path / "model.npz")
    back = sky.SkyClassifier.load(tmp_path / "model.npz")
    assert back.settings() == clf.settings()
    np.testing.assert_array_equal(back.predict(imgs[5], rois[5]), clf.predict(imgs[5], rois[5]))
    _rewrite(tmp_path / "model.npz", tmp_path / "norefine.npz", drop=["refine_table"])
    with pytest.raises(DatabaseError, match="refine_table"):
        sky.SkyClassifier.load(tmp_path / "norefine.npz")


def test_append_extends_the_database() -> None:
    imgs, masks, _ = dataset(4)
    clf = sky.SkyClassifier().fit(imgs[:2], masks[:2])
    n = len(clf.database)
    clf.fit(imgs[2:], masks[2:], append=True)
    assert len(clf.database) > n
    assert set(np.unique(clf.database.source)) == {0, 1, 2, 3}


def test_images_without_sky_and_all_sky() -> None:
    imgs, masks, _ = dataset(4)
    clf = sky.SkyClassifier(k=1).fit(imgs, masks)
    ground = imgs[0].copy()
    ground[:] = imgs[0][-1:, :]  # the bottom row everywhere: no sky
    assert clf.predict(ground).mean() < 0.05
    blue, _, _ = scene(9, sky_rows=48)  # all sky
    assert clf.predict(blue).mean() > 0.95
    # Learning from all-sky images only leaves MSRC with one class.
    with pytest.raises(DatabaseError, match="both classes"):
        sky.SkyClassifier().fit([blue], [np.ones(blue.shape[:2], bool)])
    # KNN accepts a single class and predicts it.
    knn = sky.SkyClassifier(classifier="knn", k=1).fit([blue], [np.ones(blue.shape[:2], bool)])
    assert knn.predict(imgs[0]).all()


def test_classifier_bad_input(tmp_path: Path) -> None:
    imgs, masks, _ = dataset(2)
    with pytest.raises(DatabaseError, match="empty"):
        sky.SkyClassifier().predict(imgs[0])
    with pytest.raises(DatabaseError):
        sky.SkyClassifier().save(tmp_path / "x.npz")
    clf = sky.SkyClassifier().fit(imgs, masks)
    with pytest.raises(InvalidInputError, match="roi"):
        clf.predict(imgs[0], np.zeros(imgs[0].shape[:2], bool))
    with pytest.raises(InvalidInputError):
        clf.predict(imgs[0][:, :, :2])
    with pytest.raises(InvalidInputError, match="masks"):
        sky.SkyClassifier().fit(imgs, masks[:1])
    with pytest.raises(InvalidInputError, match="no image"):
        sky.SkyClassifier().fit([], [])
    for kw in ({"classifier": "svm"}, {"q": 0}, {"refine_levels": 12}, {"k": 0}, {"purity": 0.2},
               {"invariant": "nope"}, {"descriptor": "nope"}, {"levels": 1}, {"min_region": 0},
               {"min_size": -1}, {"min_size": 2.5}, {"scale": 3}, {"texture_params": {"nope": {}}},
               {"purity": "high"}, {"window": 4}, {"window": 0}):
        with pytest.raises(InvalidInputError):
            sky.SkyClassifier(**kw)  # type: ignore[arg-type]
    # A model whose database was built with another descriptor.
    clf.save(tmp_path / "m.npz")
    _rewrite(tmp_path / "m.npz", tmp_path / "swap.npz", header={"descriptor": "affine"})
    with pytest.raises(DatabaseError, match="descriptor"):
        sky.SkyClassifier.load(tmp_path / "swap.npz")


def test_cross_validation_chooses_k() -> None:
    imgs, masks, _ = dataset(6)
    clf = sky.SkyClassifier()
    res = clf.cross_validate(imgs, masks, k_values=[1, 3, 5], folds=3)
    assert set(res) == {1, 3, 5}
    for s in res.values():
        assert s.per_image.shape == (6, 5) and 0.985 <= s.accuracy <= 1.0  # measured 0.9928
        assert s.per_image[:, 3].min() >= 0.98  # accuracy column; measured 0.9835
    best = clf.choose_k(imgs, masks, k_values=[1, 3, 5], folds=3)
    assert best == max(res, key=lambda k: (res[k].mcc, -k)) and clf.k == best
    assert len(clf.database) == 0  # cross-validation leaves the model untouched
    assert [b.tolist() for b in sky.block_folds(6, 3)] == [[0, 1], [2, 3], [4, 5]]
    with pytest.raises(InvalidInputError):
        sky.block_folds(3, 4)


def test_cli_train_classify_evaluate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    imgs, masks, _ = dataset(3)
    names, mnames = [], []
    for i, (im, m) in enumerate(zip(imgs, masks)):
        imwrite(tmp_path / f"i{i}.png", im)
        imwrite(tmp_path / f"m{i}.png", (m * 255).astype(np.uint8))
        names.append(str(tmp_path / f"i{i}.png"))
        mnames.append(str(tmp_path / f"m{i}.png"))
    model = str(tmp_path / "model.npz")
    assert cli_main(["sky", "train", "--images", *names[:2], "--masks", *mnames[:2], "--model", model,
                     "--set", "k=1", "--set", "refine=true"]) == 0
    assert sky.SkyClassifier.load(model).refine
    out = tmp_path / "out"
    assert cli_main(["sky", "classify", names[2], "--model", model, "--output", str(out)]) == 0
    from chromaseg.io import imread

    got = imread(out / "i2_sky.png", mode="gray") > 127
    assert (got == masks[2]).mean() >= 0.98  # measured 0.9835 (the Python API on the same frames)
    capsys.readouterr()
    assert cli_main(["sky", "evaluate", "--images", names[2], "--masks", mnames[2], "--model", model,
                     "--output", str(tmp_path / "s.json")]) == 0
    res = json.loads((tmp_path / "s.json").read_text())
    assert res["mean"]["accuracy"] >= 0.98  # measured 0.9835
    assert cli_main(["sky", "evaluate", "--images", names[2], "--masks", mnames[2], "--model", names[0]]) == 1
    assert "not a chromaseg database" in capsys.readouterr().err
    assert cli_main(["sky", "train", "--images", *names, "--masks", mnames[0], "--model", model]) == 1


# ------------------------------------------------------- texture descriptors


@pytest.mark.parametrize("name", sky.TEXTURE_DESCRIPTORS)
def test_texture_descriptors_are_per_region_code_histograms(name: str) -> None:
    from chromaseg import texture

    img, _, roi = scene(11, lens=True)
    labels = sky.segment(img, roi=roi).labels
    d = sky.region_descriptors(img, labels, name, roi=roi)
    params = sky.TEXTURE_DEFAULTS[name]
    codes = getattr(texture, name)(img, **params, channel_axis=-1)
    planes, bins = getattr(texture, name + "_bins")(**params)
    codes = codes.reshape(img.shape[0], img.shape[1], -1)
    assert codes.shape[2] == 3 * planes and d.hist.shape[1] == 3 * planes * bins
    n = labels.max() + 1
    ref = np.zeros((n, 3 * planes * bins))
    for r in range(n):
        sel = (labels == r) & roi
        if not sel.any():
            continue
        blocks = [np.bincount(codes[:, :, j][sel].astype(np.int64), minlength=bins) for j in range(codes.shape[2])]
        h = np.concatenate(blocks).astype(np.float64)
        ref[r] = np.sqrt(h / h.sum())
    np.testing.assert_allclose(d.hist, ref, atol=1e-6)
    hy = sky.region_descriptors(img, labels, "rgb+" + name, roi=roi)
    rgb = sky.region_descriptors(img, labels, "rgb", roi=roi)
    np.testing.assert_allclose(hy.hist @ hy.hist.T, 0.5 * (rgb.hist @ rgb.hist.T + ref @ ref.T), atol=1e-5)


def test_every_descriptor_classifies_a_synthetic_scene() -> None:
    imgs, masks, _ = dataset(3)
    for name in sky.DESCRIPTORS:
        clf = sky.SkyClassifier(name, k=1).fit(imgs[:2], masks[:2])
        acc = (clf.predict(imgs[2]) == masks[2]).mean()
        assert acc >= 0.98, name  # measured 0.9835 for all 63 (0.9792 without the refinement)


def test_segment_at_half_scale() -> None:
    import reference_regions as ref

    cv2 = pytest.importorskip("cv2")
    img, _, roi = scene(6, h=64, w=80, lens=True)
    seg = sky.segment(img, roi=roi, scale=2, q=64)
    assert seg.labels.shape == img.shape[:2]
    # The labels are those of the reduced simplified frame (OpenCV's
    # pyrDown), repeated 2 x 2.
    small = cv2.pyrDown(np.ascontiguousarray(sky.simplify(img, roi=roi)))
    want = ref.srm_slow(_quantised(small), 64.0)
    np.testing.assert_array_equal(seg.labels, np.repeat(np.repeat(want, 2, 0), 2, 1))
    assert seg.n_regions > 2
    with pytest.raises(InvalidInputError, match="scale"):
        sky.segment(img, scale=3)


def _numpy_local_affine(img: np.ndarray, window: int) -> np.ndarray:
    """(C - local mean) / local deviation over a window x window square
    clipped at the border (box sums from cumulative sums); flat windows
    (variance < 1e-9) give 0."""
    x = img.astype(np.float64)
    h, w = x.shape[:2]
    r = window // 2

    def box(v: np.ndarray) -> np.ndarray:
        c = np.zeros((h + 1, w + 1) + v.shape[2:])
        c[1:, 1:] = v.cumsum(0).cumsum(1)
        y0, y1 = np.clip(np.arange(h) - r, 0, h), np.clip(np.arange(h) + r + 1, 0, h)
        x0, x1 = np.clip(np.arange(w) - r, 0, w), np.clip(np.arange(w) + r + 1, 0, w)
        out: np.ndarray = c[y1][:, x1] - c[y0][:, x1] - c[y1][:, x0] + c[y0][:, x0]
        return out

    n = box(np.ones((h, w)))[..., None]
    mean = box(x) / n
    var = np.maximum(box(x * x) / n - mean**2, 0.0)
    return np.where(var < 1e-9, 0.0, (x - mean) / np.sqrt(np.where(var < 1e-9, 1.0, var)))


def test_classifier_window_is_the_local_affine_simplification() -> None:
    import reference_regions as ref

    imgs, masks, _ = dataset(3, h=96, w=96)
    clf = sky.SkyClassifier.paper(window=31, min_region=1, purity=0.5).fit(imgs[:2], masks[:2])
    labels = clf.predict_regions(imgs[2]).labels
    full = np.ones(imgs[2].shape[:2], bool)
    simplified = sky.simplify(imgs[2], window=31)
    raw = sky.simplify(imgs[2], window=31, transform=None)
    np.testing.assert_allclose(raw, _numpy_local_affine(imgs[2], 31), rtol=0, atol=1e-6)  # measured 1.2e-7
    np.testing.assert_allclose(simplified, _numpy_et(_numpy_local_affine(imgs[2], 31), full), rtol=0, atol=1e-3)
    np.testing.assert_array_equal(labels, ref.srm_slow(_quantised(simplified), 32.0))
    assert clf.settings()["window"] == 31
    assert not np.array_equal(labels, sky.segment(imgs[2]).labels)  # local, unlike window=None
