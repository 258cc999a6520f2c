"""chromaseg.exposure against numpy transcriptions, identities and synthetic
brackets (the real brackets are in test_realdata.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage as ndi

import chromaseg
from chromaseg import exposure
from chromaseg.errors import InvalidDtypeError, InvalidInputError

RNG = np.random.default_rng(20261213)


# --------------------------------------------------------------------------
# references
# --------------------------------------------------------------------------


def ref_activity_fft(f: np.ndarray, n: float, boundary: str) -> np.ndarray:
    """Eq. 14 literally: full complex FFT, angular frequencies, /2π; the
    mirror rule by np.pad(mode='symmetric') to 2M × 2N."""
    h, w = f.shape
    x = np.pad(f, ((0, h), (0, w)), mode="symmetric") if boundary == "mirror" else f
    hh, ww = x.shape
    u = 2 * np.pi * np.fft.fftfreq(ww)
    v = 2 * np.pi * np.fft.fftfreq(hh)
    vv, uu = np.meshgrid(v, u, indexing="ij")
    a = np.fft.ifft2(np.fft.fft2(x) * (np.exp(-n * (uu**2 + vv**2)) - 1)).real / (2 * np.pi)
    return a[:h, :w]


def ref_luma(img: np.ndarray) -> np.ndarray:
    x = img.astype(np.float64) / 255.0
    return 0.299 * x[..., 0] + 0.587 * x[..., 1] + 0.114 * x[..., 2]


def smooth_scene(h: int, w: int, seed: int = 0) -> np.ndarray:
    """A textured grey-ish scene on [0, 1]: a horizontal ramp times a
    smooth texture, slightly tinted per channel."""
    rng = np.random.default_rng(seed)
    ramp = np.linspace(0.05, 1.0, w)[None, :]
    tex = ndi.gaussian_filter(rng.random((h, w)), 1.5)
    tex = (tex - tex.min()) / (np.ptp(tex) + 1e-12)
    base = ramp * (0.6 + 0.4 * tex)
    return np.stack([base * 0.95, base, base * 0.9], axis=-1)


def bracket(h: int = 96, w: int = 128, gain: float = 4.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    s = smooth_scene(h, w, seed)
    dark = np.clip(np.round(s * 255 * 2.0 / gain), 0, 255).astype(np.uint8)
    bright = np.clip(np.round(s * 255 * 2.0), 0, 255).astype(np.uint8)
    return bright, dark


def saturated_share(img: np.ndarray) -> float:
    y = ref_luma(img)
    return float(((y >= 0.98) | (y <= 0.02)).mean())


# --------------------------------------------------------------------------
# activity
# --------------------------------------------------------------------------


@pytest.mark.parametrize("boundary", ["mirror", "periodic"])
@pytest.mark.parametrize("n", [1.0, 5.0, 10.0])
@pytest.mark.parametrize("shape", [(33, 47), (64, 64), (1, 9), (9, 1)])
def test_fft_activity_matches_transcription(boundary: str, n: float, shape: tuple[int, int]) -> None:
    img = RNG.integers(0, 256, shape).astype(np.uint8)
    got = exposure.activity(img, n, method="fft", boundary=boundary)
    want = ref_activity_fft(img / 255.0, n, boundary)
    assert got.dtype == np.float32 and got.shape == shape
    np.testing.assert_allclose(got, want, atol=2e-7)


@pytest.mark.parametrize("n", [1.0, 5.0, 10.0])
def test_spatial_activity_agrees_with_fft(n: float) -> None:
    img = (smooth_scene(80, 100)[..., 1] * 255).astype(np.uint8)
    img[30:40, 50:60] = 255
    spatial = exposure.activity(img, n)
    fft = exposure.activity(img, n, method="fft")
    scale = np.abs(fft).max()
    assert np.abs(spatial - fft).max() <= 1e-3 * scale
    # and as the sheet defines it: a Gaussian of σ = √(2N) minus the image, / 2π
    f = img / 255.0
    ref = (ndi.gaussian_filter(f, math.sqrt(2 * n), mode="reflect", truncate=4.0) - f) / (2 * np.pi)
    np.testing.assert_allclose(spatial, ref, atol=2e-6)


def test_activity_signs_and_flat_frames() -> None:
    f = np.zeros((31, 31), np.uint8)
    f[15, 15] = 255
    a = exposure.activity(f, 1.0)
    assert a[15, 15] < 0 and a[15, 17] > 0  # bright detail loses mass
    for v in (0, 128, 255):
        flat = np.full((12, 17), v, np.uint8)
        for method in ("spatial", "fft"):
            assert np.abs(exposure.activity(flat, 5.0, method=method)).max() < 1e-6


def test_activity_colour_uses_luma_or_channels() -> None:
    img = RNG.integers(0, 256, (20, 24, 3)).astype(np.uint8)
    a = exposure.activity(img, 2.0, method="fft")
    want = ref_activity_fft(ref_luma(img), 2.0, "mirror")
    np.testing.assert_allclose(a, want, atol=2e-6)
    per = exposure.activity(img, 2.0, method="fft", per_channel=True)
    assert per.shape == (20, 24, 3)
    np.testing.assert_allclose(per[..., 2], ref_activity_fft(img[..., 2] / 255.0, 2.0, "mirror"), atol=2e-7)
    # float and uint16 frames are on the unit scale
    np.testing.assert_allclose(exposure.activity(img[..., 0] / 255.0, 2.0), exposure.activity(img[..., 0], 2.0), atol=1e-6)
    u16 = img[..., 0].astype(np.uint16) * 257
    np.testing.assert_allclose(exposure.activity(u16, 2.0), exposure.activity(img[..., 0], 2.0), atol=1e-6)


# --------------------------------------------------------------------------
# saturation mask and weights
# --------------------------------------------------------------------------


def ref_classes(luma: np.ndarray, act: np.ndarray, p: exposure.FusionParams) -> tuple[np.ndarray, np.ndarray]:
    amax = np.abs(act).max()
    lim = max(p.threshold * amax, 1e-6)
    low = np.abs(act) <= lim
    over = (low & (luma >= p.over_level)) | (luma >= p.clip_high)
    under = ~over & ((low & (luma <= p.under_level)) | (luma <= p.clip_low))
    return over, under


@pytest.mark.parametrize("method", ["spatial", "fft"])
def test_saturation_classes_match_numpy(method: str) -> None:
    bright, _ = bracket()
    p = exposure.DEFAULT.replace(method=method, opening=0, dilation=0)
    s = exposure.saturation_mask(bright, p)
    luma = ref_luma(bright)
    act = ndi.median_filter(
        ref_activity_fft(luma, p.n, "mirror") if method == "fft" else
        (ndi.gaussian_filter(luma, math.sqrt(2 * p.n), mode="reflect", truncate=4.0) - luma) / (2 * np.pi),
        size=p.median_size, mode="nearest")
    np.testing.assert_allclose(s.activity, act, atol=5e-6)
    over, under = ref_classes(luma.astype(np.float32), s.activity, p)
    np.testing.assert_array_equal(s.over, over)
    np.testing.assert_array_equal(s.under, under)
    assert s.mask.dtype == np.bool_ and s.fraction == pytest.approx((over | under).mean())


def test_saturation_mask_finds_a_burnt_region_and_its_split() -> None:
    rng = np.random.default_rng(3)
    f = rng.integers(60, 190, (80, 100)).astype(np.uint8)
    f[:, 60:] = 255
    f[:20, :30] = 0
    s = exposure.saturation_mask(f)
    assert s.over[:, 64:].all() and not s.over[:, :50].any()
    assert s.under[:16, :26].all() and not s.under[30:, :].any()
    assert s.needs_restoration
    assert s.over_fraction + s.under_fraction == pytest.approx(s.fraction)
    # morphology: the dilation makes the mask cover the boundary
    assert s.over[:, 58].all()
    ok = exposure.saturation_mask(rng.integers(60, 190, (80, 100)).astype(np.uint8))
    assert not ok.needs_restoration and ok.fraction == 0.0


def test_paper_mask_uses_activity_only() -> None:
    f = np.full((40, 40), 255, np.uint8)
    f[:, :20] = RNG.integers(60, 190, (40, 20))
    paper = exposure.saturation_mask(f, exposure.PAPER, boundary="mirror")
    # the flat clipped half has zero activity; its rim next to the texture does not
    assert paper.over[:, 30:].all()
    assert not paper.over[:, :15].any()
    # the paper's plain (periodic) FFT wraps the texture round onto the far
    # border and misses the clipped pixels there: why mirror is the default
    periodic = exposure.saturation_mask(f, exposure.PAPER)
    assert periodic.over[:, 26:34].all() and not periodic.over[:, -1].any()


def test_fusion_weights_formula() -> None:
    h, w = 30, 40
    fp, fs = RNG.random((h, w)), RNG.random((h, w))
    fp[0, :5] = 1.0  # primary clipped, secondary not
    fs[1, :5] = 0.0  # secondary clipped, primary not
    fs[0, :5] = 0.5
    fp[1, :5] = 0.5
    ap, as_ = RNG.normal(size=(h, w)), RNG.normal(size=(h, w))
    got = exposure.fusion_weights(fp, fs, ap, as_, sigma=0.3, floor=0.02)
    amax = max(np.abs(ap).max(), np.abs(as_).max())
    wp = (np.abs(ap) / amax + 0.02) * np.exp(-((fp - 0.5) ** 2) / (2 * 0.09))
    ws = (np.abs(as_) / amax + 0.02) * np.exp(-((fs - 0.5) ** 2) / (2 * 0.09))
    want = ws / (wp + ws)
    cp = (fp >= 0.97) | (fp <= 0.03)
    cs = (fs >= 0.97) | (fs <= 0.03)
    want = np.where(cp & ~cs, 1.0, np.where(cs & ~cp, 0.0, want))
    np.testing.assert_allclose(got, want, rtol=2e-3, atol=2e-4)
    assert got.dtype == np.float32 and 0 <= got.min() and got.max() <= 1


# --------------------------------------------------------------------------
# radiometric and geometric alignment
# --------------------------------------------------------------------------


def test_histogram_mapping_recovers_a_gamma_response() -> None:
    s = smooth_scene(120, 160)
    dark = np.round(255 * (s * 0.25) ** (1 / 2.2)).astype(np.uint8)
    bright = np.clip(np.round(255 * np.minimum(s, 1.0) ** (1 / 2.2)), 0, 255).astype(np.uint8)
    lut, ratio = exposure.intensity_mapping(dark, bright, knee=None)
    # the true mapping: x -> 255 ((x/255)^2.2 * 4)^(1/2.2) = x * 4^(1/2.2)
    g = 4 ** (1 / 2.2)
    lv = np.arange(256)
    used = (lv >= np.percentile(dark, 2)) & (lv <= np.percentile(dark, 98)) & (lv * g < 250)
    assert np.abs(lut[:, used] - lv[used] * g).max() < 4.0
    assert ratio == pytest.approx(g, rel=0.05)
    assert (np.diff(lut, axis=1) >= 0).all()


def test_joint_ratio_exposure_and_none_mappings() -> None:
    bright, dark = bracket(gain=2.0)
    lv = np.arange(256, dtype=np.float32)
    lut, _ = exposure.intensity_mapping(dark, bright, method="none", knee=None)
    np.testing.assert_array_equal(lut, np.tile(lv, (3, 1)))
    lut, ratio = exposure.intensity_mapping(dark, bright, method="exposure", exposure_values=(8.0, 10.0),
                                            gamma=2.0, knee=None)
    np.testing.assert_allclose(lut, np.tile(lv * 2.0, (3, 1)), rtol=1e-6)
    assert ratio == pytest.approx(2.0)
    for method in ("joint", "ratio"):
        lut, ratio = exposure.intensity_mapping(dark, bright, method=method, knee=None)
        assert ratio == pytest.approx(2.0, rel=0.08), method
    lut, _ = exposure.intensity_mapping(dark, bright, method="ratio", knee=None)
    np.testing.assert_allclose(lut[:, 1:] / lv[1:], np.repeat(lut[:, 100:101] / 100, 255, axis=1), rtol=1e-5)


def test_rolloff_is_monotone_and_bounded() -> None:
    bright, dark = bracket(gain=8.0)
    raw, _ = exposure.intensity_mapping(dark, bright, knee=None)
    lut, _ = exposure.intensity_mapping(dark, bright, knee=0.75, white=0.94)
    assert raw.max() > 255  # the brightening table leaves the range ...
    assert (np.diff(lut, axis=1) >= -1e-4).all()
    assert lut.max() <= 0.94 * 255 + 1e-3  # ... and is rolled off below white
    below = raw <= 0.75 * 255
    np.testing.assert_allclose(lut[below], raw[below], rtol=1e-6)  # identity under the knee, no toe
    # a darkening table gets the toe instead, and keeps its highlights
    down, _ = exposure.intensity_mapping(bright, dark, knee=0.75, white=0.94)
    assert down.min() >= 255 * 0.06 - 1e-3
    same, _ = exposure.intensity_mapping(bright, bright)
    np.testing.assert_allclose(same, np.tile(np.arange(256.0), (3, 1)), atol=1.0)  # identity stays


@pytest.mark.parametrize("shift", [(3, -5), (-7, 2), (0, 0)])
def test_phase_correlation_recovers_shifts(shift: tuple[int, int]) -> None:
    ref = ndi.gaussian_filter(RNG.random((96, 120)), 2)
    mov = np.roll(ref, shift, axis=(0, 1))
    dy, dx, resp = exposure.phase_correlation(ref, mov)
    assert (round(dy), round(dx)) == (-shift[0], -shift[1])
    assert 0 < resp <= 1


def test_phase_correlation_subpixel() -> None:
    big = ndi.gaussian_filter(RNG.random((200, 240)), 3)
    ref = big[50:150, 60:180]
    mov = ndi.shift(big, (0.0, 0.5), order=3, mode="nearest")[50:150, 60:180]
    dy, dx, _ = exposure.phase_correlation(ref, mov)
    assert abs(dy) < 0.2 and abs(dx + 0.5) < 0.25  # moving is 0.5 px right of the reference


# --------------------------------------------------------------------------
# fuse
# --------------------------------------------------------------------------


@pytest.mark.parametrize("params", [exposure.DEFAULT, exposure.PAPER], ids=["default", "paper"])
def test_fuse_restores_a_synthetic_bracket(params: exposure.FusionParams) -> None:
    bright, dark = bracket(gain=4.0)
    r = exposure.fuse(bright, dark, params)
    assert r.restored and r.image.dtype == np.uint8 and r.image.shape == bright.shape
    assert saturated_share(r.image) < saturated_share(bright)
    # the restored region carries the scene's structure: it correlates with
    # the dark frame where the bright one is clipped
    clipped = ref_luma(bright) >= 0.98
    assert clipped.mean() > 0.2
    y, d = ref_luma(r.image)[clipped], ref_luma(dark)[clipped]
    assert np.corrcoef(y, d)[0, 1] > 0.9
    # the primary's well-exposed pixels are kept (up to the blend) with the
    # radiometric alignment; the paper's unaligned blend darkens them
    good = (ref_luma(bright) > 0.2) & (ref_luma(bright) < 0.6)
    change = np.abs(r.image[good].astype(int) - bright[good]).mean()
    if params is exposure.DEFAULT:
        assert change < 6
    else:
        assert change > 2 * np.abs(exposure.fuse(bright, dark).image[good].astype(int) - bright[good]).mean()
    assert set(r.timings) == {"detect", "align", "blend"} and all(v >= 0 for v in r.timings.values())


def test_fuse_identical_frames_is_identity() -> None:
    bright, _ = bracket()
    r = exposure.fuse(bright, bright)
    assert r.restored
    assert np.abs(r.image.astype(int) - bright).max() <= 1


def test_fuse_skips_unsaturated_frames() -> None:
    img = (smooth_scene(64, 80) * 150 + 40).astype(np.uint8)
    r = exposure.fuse(img, img // 2)
    assert not r.restored and r.image is not None and r.weights is None
    np.testing.assert_array_equal(r.image, img)
    assert r.timings["blend"] == 0.0


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64])
@pytest.mark.parametrize("grey", [False, True])
def test_fuse_keeps_shape_and_dtype(dtype: type, grey: bool) -> None:
    bright, dark = bracket()
    if grey:
        bright, dark = bright[..., 1], dark[..., 1]
    if dtype is np.uint16:
        bright, dark = bright.astype(np.uint16) * 257, dark.astype(np.uint16) * 257
    elif dtype in (np.float32, np.float64):
        bright, dark = (bright / 255.0).astype(dtype), (dark / 255.0).astype(dtype)
    r = exposure.fuse(bright, dark)
    assert r.image.dtype == dtype and r.image.shape == bright.shape
    assert r.restored and np.isfinite(r.image.astype(np.float64)).all()
    # the same restoration whatever the dtype (8-bit tables, float blend)
    b8, d8 = bracket()
    ref = exposure.fuse(b8[..., 1], d8[..., 1]).image if grey else exposure.fuse(b8, d8).image
    scale = {np.uint8: 1.0, np.uint16: 1 / 257, np.float32: 255.0, np.float64: 255.0}[dtype]
    assert np.abs(r.image.astype(np.float64) * scale - ref).mean() < 1.5


@pytest.mark.parametrize("level", [0, 255, 128])
def test_fuse_constant_frames(level: int) -> None:
    prim = np.full((40, 50, 3), level, np.uint8)
    sec = np.full((40, 50, 3), level // 3, np.uint8)
    r = exposure.fuse(prim, sec)
    assert r.image.dtype == np.uint8
    if level == 128:
        assert not r.restored
    else:
        assert r.restored and r.saturation.fraction == 1.0
    for p in (exposure.PAPER, exposure.DEFAULT):
        out = exposure.fuse(prim, sec, p).image
        assert out.shape == prim.shape


def test_fuse_with_homography_and_phase() -> None:
    bright, dark = bracket(120, 160)
    ident = exposure.fuse(bright, dark, homography=np.eye(3))
    plain = exposure.fuse(bright, dark)
    np.testing.assert_array_equal(ident.image, plain.image)
    shifted = np.roll(dark, (0, 4), axis=(0, 1))
    r = exposure.fuse(bright, shifted, geometric="phase")
    assert r.shift is not None and abs(r.shift[1] + 4) < 0.6 and abs(r.shift[0]) < 0.6


def test_fuse_bad_input() -> None:
    bright, dark = bracket()
    with pytest.raises(InvalidInputError, match="shape"):
        exposure.fuse(bright, dark[:-1])
    with pytest.raises(InvalidDtypeError, match="dtype"):
        exposure.fuse(bright, dark.astype(np.uint16))
    with pytest.raises(InvalidInputError, match="grey"):
        exposure.fuse(bright, dark[..., 0])
    bad = (bright / 255.0).astype(np.float32)
    bad[3, 3, 0] = np.nan
    with pytest.raises(InvalidInputError, match="NaN"):
        exposure.fuse(bad, bad)
    with pytest.raises(InvalidInputError, match="empty"):
        exposure.fuse(np.zeros((0, 4, 3), np.uint8), np.zeros((0, 4, 3), np.uint8))
    with pytest.raises(InvalidDtypeError):
        exposure.fuse(bright.astype(bool), dark.astype(bool))
    with pytest.raises(InvalidInputError, match="channels"):
        exposure.fuse(np.zeros((4, 4, 2), np.uint8), np.zeros((4, 4, 2), np.uint8))
    with pytest.raises(InvalidInputError, match="unknown"):
        exposure.fuse(bright, dark, nonsense=1)
    with pytest.raises(InvalidInputError, match="median_size"):
        exposure.fuse(bright, dark, median_size=4)
    with pytest.raises(InvalidInputError, match="exposure_values"):
        exposure.fuse(bright, dark, radiometric="exposure")
    with pytest.raises(InvalidInputError, match="homography"):
        exposure.fuse(bright, dark, homography=np.eye(2))
    with pytest.raises(InvalidInputError, match="n"):
        exposure.activity(bright, -1.0)
    # errors are ValueError / TypeError too
    with pytest.raises(ValueError):
        exposure.fuse(bright, dark[:-1])


# --------------------------------------------------------------------------
# streams and exposure values
# --------------------------------------------------------------------------


def test_fuser_skips_and_counts() -> None:
    bright, dark = bracket()
    ok = (smooth_scene(96, 128) * 150 + 40).astype(np.uint8)
    fuser = exposure.ExposureFuser()
    results = [fuser.process(f, s) for f, s in ((ok, ok), (bright, dark), (ok, ok))]
    assert [r.restored for r in results] == [False, True, False]
    assert (fuser.frames, fuser.restored, fuser.skipped) == (3, 1, 2)
    np.testing.assert_array_equal(results[1].image, exposure.fuse(bright, dark).image)
    assert fuser.clipped_fraction(bright) == pytest.approx(
        float(((ref_luma(bright) >= 0.97) | (ref_luma(bright) <= 0.03)).mean()), abs=1e-3)
    with pytest.raises(InvalidInputError):
        exposure.ExposureFuser(skip_below=2.0)


def test_exposure_value_helpers() -> None:
    assert exposure.exposure_value(1.0, 1.0) == 0.0
    assert exposure.exposure_value(4.0, 1 / 4) == pytest.approx(6.0)
    assert exposure.exposure_time(6.0, 4.0) == pytest.approx(0.25)
    # eq. 3: twice too bright -> one EV more (half the light)
    assert exposure.next_exposure_value(10.0, 0.6, 0.3) == pytest.approx(11.0)
    assert exposure.secondary_exposure_value(9.0) == 11.0
    assert exposure.exposure_ratio(9.0, 11.0) == 4.0
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(InvalidInputError):
            exposure.exposure_value(bad, 1.0)
        with pytest.raises(InvalidInputError):
            exposure.next_exposure_value(1.0, bad, 0.5)


def test_fuse_cli(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from chromaseg import cli, io

    bright, dark = bracket()
    io.imwrite(tmp_path / "b.png", bright)
    io.imwrite(tmp_path / "d.png", dark)
    out = tmp_path / "out"
    assert cli.main(["fuse", "--primary", str(tmp_path / "b.png"), "--secondary", str(tmp_path / "d.png"),
                     "--output", str(out), "--masks"]) == 0
    fused = io.imread(out / "b_fused.png")
    np.testing.assert_array_equal(fused, exposure.fuse(bright, dark).image)
    assert (out / "b_saturation.png").exists() and (out / "results.json").exists()
    assert cli.main(["fuse", "--primary", str(tmp_path / "b.png"), "--secondary", str(tmp_path / "d.png"),
                     "--output", str(out), "--set", "levels=0"]) == 2


def test_top_level_exports() -> None:
    assert chromaseg.exposure is exposure
    assert {"fuse", "ExposureFuser", "activity", "saturation_mask"} <= set(exposure.__all__)
