"""Stage-by-stage tests of :func:`chromaseg.exposure.fuse` (issue 15, item 0).

Each test builds a synthetic scene from a known radiance (so the truth is
known without chromaseg) in which one stage of the pipeline is needed, and
either compares the stage with an independent transcription (scipy, OpenCV,
numpy formulas from the docstrings) or turns the stage off through the
public parameters and asserts that the result gets measurably worse, by a
stated margin. The measured values (current main) are in the comments next
to each margin; the margins are about half the measured gaps.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import pytest
from scipy import ndimage as ndi
from scipy.stats import spearmanr

from chromaseg import exposure as ex

H, W = 96, 128


# --------------------------------------------------------------------------
# scenes and measures (numpy / scipy only)
# --------------------------------------------------------------------------


def texture(h: int, w: int, seed: int, sigma: float = 1.5) -> np.ndarray:
    """A smooth random texture on [0, 1]."""
    t = ndi.gaussian_filter(np.random.default_rng(seed).random((h, w)), sigma)
    return (t - t.min()) / np.ptp(t)


def ramp_scene(h: int = H, w: int = W, seed: int = 0) -> np.ndarray:
    """Radiance on [0, 1]: a left-to-right ramp times a texture, tinted."""
    base = np.linspace(0.05, 1.0, w)[None, :] * (0.6 + 0.4 * texture(h, w, seed))
    return np.stack([base * 0.95, base, base * 0.9], axis=-1)


def camera(radiance: np.ndarray, gain: float, offset: float = 0.0) -> np.ndarray:
    """A linear 8-bit camera: clip(round(255 · gain · L − offset))."""
    return np.clip(np.round(radiance * 255.0 * gain - offset), 0, 255).astype(np.uint8)


def luma(img: np.ndarray) -> np.ndarray:
    x = np.asarray(img, dtype=np.float64) / 255.0
    return 0.299 * x[..., 0] + 0.587 * x[..., 1] + 0.114 * x[..., 2]


def saturated_share(img: np.ndarray) -> float:
    y = luma(img)
    return float(((y >= 0.98) | (y <= 0.02)).mean())


def corr(a: np.ndarray, b: np.ndarray, where: np.ndarray) -> float:
    """Pearson correlation of two images over a region (0 when one is flat)."""
    x, y = np.asarray(a, np.float64)[where], np.asarray(b, np.float64)[where]
    if x.std() < 1e-12 or y.std() < 1e-12:
        return 0.0
    return float(np.corrcoef(x, y)[0, 1])


def seam_score(out: np.ndarray, truth: np.ndarray, region: np.ndarray) -> float:
    """Correlation of the output's Laplacian with the truth's in a band of
    ±4 px around the boundary of ``region``: 1 when the blend leaves the
    scene's structure there intact, low when it adds seams or halos."""
    band = ndi.binary_dilation(region, iterations=4) & ~ndi.binary_erosion(region, iterations=4)
    return corr(ndi.laplace(luma(out)), ndi.laplace(truth), band)


def highlight_rolloff(x: np.ndarray, knee: float, white: float) -> np.ndarray:
    """The documented roll-off: knee + s (1 − e^{−(x − knee)/s}) above the
    knee, s = white − knee, slope 1 at the knee (8-bit scale)."""
    span = white - knee
    x = np.asarray(x, dtype=np.float64)
    return np.where(x > knee, knee + span * -np.expm1(-(np.maximum(x, knee) - knee) / span), x)


def weights(r: ex.FusionResult) -> np.ndarray:
    """The secondary's weights of a restored result."""
    assert r.restored and r.weights is not None
    return r.weights


def bright_bracket(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(primary, secondary, truth luma): a primary at gain 2 (a third of it
    clipped) and a secondary 2 EV darker (gain 1/2)."""
    s = ramp_scene(seed=seed)
    return camera(s, 2.0), camera(s, 0.5), luma(s * 255.0)


# --------------------------------------------------------------------------
# a dark primary restored from a brighter secondary
# --------------------------------------------------------------------------


def dark_bracket() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A dark primary whose shadows are crushed to 0 (gain 1/2, black level
    20) and a secondary 2 EV brighter (gain 2)."""
    s = ramp_scene(seed=4)
    return camera(s, 0.5, offset=20.0), camera(s, 2.0), luma(s * 255.0)


def test_dark_primary_is_restored_from_a_brighter_secondary() -> None:
    prim, sec, truth = dark_bracket()
    crushed = prim.max(axis=-1) == 0
    assert 0.1 < crushed.mean() < 0.4  # measured 0.16
    r = ex.fuse(prim, sec)
    assert r.restored and r.saturation.under_fraction > 0.15 and r.saturation.over_fraction == 0.0
    # the crushed shadows are under-exposed and taken from the secondary
    assert float(weights(r)[crushed].mean()) > 0.8  # measured 1.0
    assert saturated_share(r.image) < 0.01  # measured 0.0000 (primary 0.23)
    # they carry the scene's structure (the primary is flat there)
    assert corr(luma(prim), truth, crushed) == 0.0
    assert corr(luma(r.image), truth, crushed) > 0.75  # measured 0.88
    # the whole image still orders like the scene
    assert spearmanr(luma(r.image).ravel(), truth.ravel())[0] > 0.98  # measured 0.996


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason=(
        "darkening table: _rolloff's mirrored toe (knee=0.5) maps every table value below 255·(1 − knee) = 127.5 "
        "into (51, 127.5], and the histogram table of a crushed primary is ~0 for secondary levels 0-90, so the "
        "aligned secondary is a flat ~65 levels there; blended by the soft weights it lifts the dark primary's "
        "well-exposed pixels by +39 levels on average (the mirrored bright case moves them 12), and with "
        "alignment_band='full' the restored shadows are flat (spread < 2 levels, structure lost)"
    ),
)
def test_dark_primary_stays_photometrically_consistent() -> None:
    prim, sec, truth = dark_bracket()
    r = ex.fuse(prim, sec)
    y = luma(prim)
    good = (y > 0.1) & (y < 0.9)
    # the mirrored bright case (bright_bracket) measures 11.8 levels
    change = float(np.abs(r.image[good].astype(int) - prim[good]).mean())
    assert change < 15.0, change  # measured 39.1
    # the restored shadows keep the scene's structure with the full-band alignment too
    full = ex.fuse(prim, sec, alignment_band="full")
    assert corr(luma(full.image), truth, prim.max(axis=-1) == 0) > 0.75  # measured -0.85


# --------------------------------------------------------------------------
# geometric alignment
# --------------------------------------------------------------------------


def _homography() -> np.ndarray:
    """Secondary pixel → primary pixel: 2° rotation about the centre, a
    (6, −4) px shift and a slight perspective."""
    c, s = np.cos(np.deg2rad(2.0)), np.sin(np.deg2rad(2.0))
    t = np.array([[1, 0, W / 2], [0, 1, H / 2], [0, 0, 1.0]])
    rot = np.array([[c, -s, 6.0], [s, c, -4.0], [2e-5, -1e-5, 1.0]])
    return t @ rot @ np.linalg.inv(t)


def test_non_identity_homography_aligns_the_secondary() -> None:
    s = ramp_scene(seed=1)
    prim, truth = camera(s, 2.0), luma(s * 255.0)
    mat = _homography()
    # the secondary camera sees the scene at H q: sec(q) = scene(H q) (OpenCV)
    sec = camera(cv2.warpPerspective(s, mat, (W, H), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                     borderMode=cv2.BORDER_REPLICATE), 0.5)
    clipped = luma(prim) >= 0.98
    inner = ndi.binary_erosion(clipped, iterations=3)
    inner[:10], inner[-10:], inner[:, -10:] = False, False, False
    r = ex.fuse(prim, sec, homography=mat)
    off = ex.fuse(prim, sec)  # the stage turned off: the misregistered secondary as it is
    # the aligned secondary, warped back by OpenCV, as the reference of the warp stage
    back = cv2.warpPerspective(sec, mat, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    ref = ex.fuse(prim, back)
    assert float(np.abs(r.image[inner].astype(int) - ref.image[inner]).mean()) < 1.5  # measured 0.43
    good = corr(luma(r.image), truth, inner)
    bad = corr(luma(off.image), truth, inner)
    assert good > 0.97  # measured 0.996
    assert good - bad > 0.15  # measured 0.996 against 0.667
    # primary pixels the warped secondary does not reach get no weight (OpenCV's coverage)
    reach = cv2.warpPerspective(np.ones((H, W), np.float32), mat, (W, H), flags=cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    outside = reach < 0.5
    assert outside.sum() > 300
    assert float(np.abs(weights(r)[outside]).max()) == 0.0


def test_phase_alignment_stage_off_is_worse() -> None:
    big = ramp_scene(H + 20, W + 20, seed=2)
    s = big[10:-10, 10:-10]
    prim, truth = camera(s, 2.0), luma(s * 255.0)
    sec = camera(big[10:-10, 16:W + 16], 0.5)  # the secondary sees the scene 6 px further right
    clipped = ndi.binary_erosion(luma(prim) >= 0.98, iterations=3)
    on = ex.fuse(prim, sec, geometric="phase")
    off = ex.fuse(prim, sec)
    assert on.shift is not None and abs(on.shift[1] - 6.0) < 0.5 and abs(on.shift[0]) < 0.5
    good, bad = corr(luma(on.image), truth, clipped), corr(luma(off.image), truth, clipped)
    assert good > 0.97  # measured 0.988 (shift 5.82 px)
    assert good - bad > 0.2  # measured 0.988 against 0.512


# --------------------------------------------------------------------------
# radiometric alignment: strength, band, level, roll-off (transcriptions)
# --------------------------------------------------------------------------

#: A per-pixel blend (one level, binary unfeathered mask weights) so that,
#: where the weight is 1, the output is the aligned secondary itself.
PLAIN: dict[str, Any] = dict(
    weights="mask", feather=0.0, levels=1, protect=None,
    radiometric="exposure", exposure_values=(0.0, 2.0 * 2.2), gamma=2.2,
)


@pytest.mark.parametrize("strength", [0.0, 0.5, 1.0])
@pytest.mark.parametrize(("knee", "white"), [(0.5, 0.8), (0.7, 0.95)])
def test_full_band_alignment_matches_the_roll_off_transcription(strength: float, knee: float, white: float) -> None:
    prim, sec, _ = bright_bracket()
    r = ex.fuse(prim, sec, alignment_band="full", alignment_strength=strength, knee=knee, white=white, **PLAIN)
    inside = weights(r) == 1.0
    assert inside.mean() > 0.25
    # exposure gain 2^((EV_s − EV_p)/γ) = 4, rolled off above the knee, mixed with strength λ
    table = highlight_rolloff(4.0 * np.arange(256), 255.0 * knee, 255.0 * white)
    expected = np.clip(np.round((1 - strength) * sec + strength * table[sec]), 0, 255)
    assert np.abs(r.image[inside].astype(int) - expected[inside]).max() <= 1
    # elsewhere the weight is 0 and the primary is kept as it is
    np.testing.assert_array_equal(r.image[weights(r) == 0.0], prim[weights(r) == 0.0])


def test_base_band_alignment_keeps_the_secondary_detail() -> None:
    """alignment_band="base": only the low-pass band is mapped, so the
    restored detail has the secondary's own contrast (the full band
    multiplies it by the table's slope)."""
    prim, sec, _ = bright_bracket()
    base = ex.fuse(prim, sec, alignment_band="base", **PLAIN)
    full = ex.fuse(prim, sec, alignment_band="full", **PLAIN)
    inside = ndi.binary_erosion(weights(base) == 1.0, iterations=6)
    assert inside.mean() > 0.1

    def detail(x: np.ndarray) -> np.ndarray:
        y = luma(x)
        return y - ndi.gaussian_filter(y, 2.0)

    ds, db, df = detail(sec), detail(base.image), detail(full.image)
    assert corr(db, ds, inside) > 0.95  # measured 0.999
    ratio_base = float(db[inside].std() / ds[inside].std())
    ratio_full = float(df[inside].std() / ds[inside].std())
    assert 0.8 < ratio_base < 1.25, ratio_base  # measured 1.0
    assert abs(ratio_full - ratio_base) > 0.3, (ratio_full, ratio_base)  # measured full 0.465
    # the base band is the aligned one: far above the unaligned secondary, near the full band
    mb, mf, ms = (float(luma(x)[inside].mean()) for x in (base.image, full.image, sec))
    assert mb > ms + 0.3 and abs(mb - mf) < 0.1, (mb, mf, ms)  # measured 0.70, 0.77, 0.25


def test_protect_matches_its_transcription() -> None:
    """After the blend, values above 255·protect are rolled off towards
    255·(protect + 0.6 (1 − protect)) in proportion to min(1, 2w)."""
    prim, sec, _ = bright_bracket()
    kw: dict[str, Any] = dict(knee=0.7, white=0.99)
    raw = ex.fuse(prim, sec, protect=None, **kw)
    got = ex.fuse(prim, sec, protect=0.92, **kw)
    np.testing.assert_array_equal(weights(raw), weights(got))
    x = raw.image.astype(np.float64)
    soft = highlight_rolloff(x, 255 * 0.92, 255 * (0.92 + 0.6 * 0.08))
    k = np.minimum(2.0 * weights(raw), 1.0)[..., None]
    expected = np.round(x + k * (soft - x))
    ok = raw.image < 255  # the transcription starts from the rounded, clipped output
    assert (got.image != raw.image).any()
    assert np.abs(got.image[ok].astype(int) - expected[ok]).max() <= 1
    # the pixels the secondary has no weight in are left as the blend made them
    np.testing.assert_array_equal(got.image[weights(got) == 0], raw.image[weights(got) == 0])


def test_feathered_mask_weights_match_scipy() -> None:
    prim, sec, _ = bright_bracket()
    for sigma in (1.5, 4.0):
        r = ex.fuse(prim, sec, weights="mask", feather=sigma)
        ys = luma(sec)
        m = (r.saturation.over & (ys < 0.97)) | (r.saturation.under & (ys > 0.03))
        ref = np.clip(ndi.gaussian_filter(m.astype(np.float64), sigma, mode="reflect", truncate=4.0), 0, 1)
        np.testing.assert_allclose(weights(r), ref, atol=1e-3)


# --------------------------------------------------------------------------
# one stage turned off at a time: the result gets measurably worse
# --------------------------------------------------------------------------


def plateau_scene() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A camera with a soft shoulder: the bright half is a flat plateau at
    230 (luma 0.9, above over_level but below the clip rule's 0.97), so only
    the near-zero activity finds it."""
    s = ramp_scene(seed=0)
    return np.minimum(camera(s, 2.0), 230).astype(np.uint8), camera(s, 0.5), luma(s * 255.0)


def glints_scene() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Twelve small specular glints (σ 2.5 px, clipped in the primary) on a
    mid-grey texture: too small for a zero-activity plateau, so only the
    clip rule finds them."""
    rng = np.random.default_rng(3)
    yy, xx = np.mgrid[:H, :W]
    glint = np.zeros((H, W))
    for cy, cx in rng.integers(8, [H - 8, W - 8], (12, 2)):
        glint += 1.2 * np.exp(-((yy - cy) ** 2 + (xx - cx) ** 2) / (2 * 2.5**2))
    s = np.repeat((0.35 + 0.2 * texture(H, W, 5) + glint)[..., None], 3, axis=-1)
    return camera(s, 1.0), camera(s, 0.5), luma(s * 255.0)


def hot_pixels_scene() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The bright bracket with 40 isolated hot pixels (255) in the primary's
    well-exposed part: the clip rule flags them, the opening must remove them."""
    s = ramp_scene(seed=7)
    prim, sec = camera(s, 2.0), camera(s, 0.5)
    hot = np.zeros((H, W), bool)
    hot.flat[np.random.default_rng(3).integers(0, H * W, 40)] = True
    hot &= (luma(prim) > 0.15) & (luma(prim) < 0.6)
    prim[hot] = 255
    return prim, sec, hot


def test_activity_detection_off_leaves_an_unclipped_plateau() -> None:
    prim, sec, truth = plateau_scene()
    plateau = luma(prim) >= 0.89
    assert plateau.mean() > 0.3 and not (luma(prim) >= 0.97).any()
    on = ex.fuse(prim, sec)
    off = ex.fuse(prim, sec, threshold=0.0)  # nothing has |a| <= 0
    assert on.restored and not off.restored
    good, bad = corr(luma(on.image), truth, plateau), corr(luma(off.image), truth, plateau)
    assert good > 0.95  # measured 0.978
    assert good - bad > 0.25  # measured 0.978 against 0.423


def test_clip_rule_off_misses_small_glints() -> None:
    prim, sec, truth = glints_scene()
    glints = luma(prim) >= 0.98
    assert 0.02 < glints.mean() < 0.06
    on = ex.fuse(prim, sec)
    off = ex.fuse(prim, sec, clip_high=2.0, clip_low=-1.0)
    assert saturated_share(on.image) < 0.002  # measured 0.0000
    assert saturated_share(off.image) - saturated_share(on.image) > 0.015  # measured 0.034
    assert corr(luma(on.image), truth, glints) - corr(luma(off.image), truth, glints) > 0.3  # 0.81 against 0.23


def test_median_off_keeps_the_primary_noise_in_crushed_shadows() -> None:
    """A dark primary whose crushed shadows hold sensor noise (σ 6 levels):
    without the activity median, the noise's activity gives the primary
    weight there (noise looks like information) and the restored shadows
    keep the noise instead of the secondary's structure."""
    s = ramp_scene(seed=4)
    noise = np.random.default_rng(9).normal(0.0, 6.0, (H, W, 1))
    prim = np.clip(np.round(s * 255 * 0.5 - 20 + noise), 0, 255).astype(np.uint8)
    sec, truth = camera(s, 2.0), luma(s * 255.0)
    crushed = (s * 255 * 0.5 - 20).max(axis=-1) < 0
    assert crushed.mean() > 0.1
    on = ex.fuse(prim, sec)
    off = ex.fuse(prim, sec, median_size=1)
    good, bad = corr(luma(on.image), truth, crushed), corr(luma(off.image), truth, crushed)
    assert good > 0.8, good  # measured 0.869
    assert good - bad > 0.2, (good, bad)  # measured 0.869 against 0.503
    assert float(weights(on)[crushed].mean()) > float(weights(off)[crushed].mean())


def test_opening_off_restores_around_hot_pixels() -> None:
    prim, sec, hot = hot_pixels_scene()
    assert hot.sum() >= 10
    around = ndi.binary_dilation(hot, iterations=5) & ~hot
    on = ex.fuse(prim, sec, weights="mask")
    off = ex.fuse(prim, sec, weights="mask", opening=0)
    cover_on, cover_off = float(weights(on)[around].mean()), float(weights(off)[around].mean())
    assert cover_on < 0.05 and cover_off - cover_on > 0.2, (cover_on, cover_off)  # measured 0.002 against 0.384
    change = [float(np.abs(r.image[around].astype(int) - prim[around]).mean()) for r in (on, off)]
    assert change[1] - change[0] > 0.4, change  # measured 7.4 against 8.3 levels


@pytest.mark.parametrize(
    ("stage", "on", "off", "margin"),
    [
        # weights="mask": the dilation covers the clipped region's rim
        ("dilation", {}, dict(dilation=0), 0.06),  # seam 0.922 against 0.795
        ("feather", {}, dict(feather=0.0), 0.05),  # seam 0.922 against 0.817
        # the pyramid blend of a hard (unfeathered) mask
        ("pyramid", dict(feather=0.0), dict(feather=0.0, levels=1), 0.3),  # seam 0.817 against 0.179
    ],
)
def test_mask_blend_stage_off_adds_seams(stage: str, on: dict[str, Any], off: dict[str, Any], margin: float) -> None:
    prim, sec, truth = bright_bracket()
    clipped = luma(prim) >= 0.98
    kept = ex.fuse(prim, sec, weights="mask", **on)
    worse = ex.fuse(prim, sec, weights="mask", **off)
    good, bad = seam_score(kept.image, truth, clipped), seam_score(worse.image, truth, clipped)
    assert good > 0.78, good  # measured 0.922 (0.817 unfeathered)
    assert good - bad > margin, (stage, good, bad)


def test_pyramid_off_adds_seams_with_the_default_weights() -> None:
    prim, sec, truth = bright_bracket()
    clipped = luma(prim) >= 0.98
    good = seam_score(ex.fuse(prim, sec).image, truth, clipped)
    bad = seam_score(ex.fuse(prim, sec, levels=1).image, truth, clipped)
    assert good > 0.7 and good - bad > 0.4, (good, bad)  # measured 0.757 against -0.026


def test_radiometric_alignment_off_moves_the_primary() -> None:
    prim, sec, _ = bright_bracket()
    y = luma(prim)
    good = (y > 0.1) & (y < 0.9)
    change = {}
    cases: list[tuple[str, dict[str, Any]]] = [
        ("on", {}), ("none", dict(radiometric="none")), ("strength 0", dict(alignment_strength=0.0)),
    ]
    for tag, kw in cases:
        change[tag] = float(np.abs(ex.fuse(prim, sec, **kw).image[good].astype(int) - prim[good]).mean())
    assert change["on"] < 15.0, change  # measured 11.8
    assert change["none"] - change["on"] > 15.0 and change["strength 0"] - change["on"] > 15.0, change  # 42.6


@pytest.mark.parametrize(("off", "margin"), [(dict(alignment_band="full"), 0.01), (dict(alignment_level=1), 0.03)])
def test_base_band_alignment_off_loses_the_restored_structure(off: dict[str, Any], margin: float) -> None:
    prim, sec, truth = bright_bracket()
    clipped = luma(prim) >= 0.98
    good = corr(luma(ex.fuse(prim, sec).image), truth, clipped)
    bad = corr(luma(ex.fuse(prim, sec, **off).image), truth, clipped)
    assert good > 0.99, good  # measured 0.995
    assert good - bad > margin, (off, good, bad)  # full 0.969, level 1 0.924


def test_protect_and_roll_off_off_clip_restored_highlights() -> None:
    prim, sec, _ = bright_bracket()
    clipped = luma(prim) >= 0.98
    share = {}
    cases: list[tuple[str, dict[str, Any]]] = [
        ("default", {}),
        ("protect off", dict(knee=0.7, white=0.99, protect=None)),
        ("roll-off and protect off", dict(knee=0.98, white=1.0, protect=None)),
    ]
    for tag, kw in cases:
        out = ex.fuse(prim, sec, **kw).image
        share[tag] = float((out[clipped] >= 250).any(axis=-1).mean())
    assert share["default"] < 0.001, share  # measured 0.0
    assert share["protect off"] - share["default"] > 0.002, share  # measured 0.0057
    assert share["roll-off and protect off"] - share["default"] > 0.008, share  # measured 0.0159
