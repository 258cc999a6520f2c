"""The sky model remembers how its ROI was chosen in ``fit`` and uses the same
rule by default in ``predict`` / ``predict_regions`` (and after save / load);
an explicit ``roi=`` overrides it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from chromaseg import DatabaseError, InvalidInputError, sky


def _fisheye(seed: int, n: int = 64) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A synthetic upward fisheye frame: a lens circle on a white surround,
    blue sky in the upper part of the circle, dark buildings below."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:n, 0:n]
    c = (n - 1) / 2
    lens = (yy - c) ** 2 + (xx - c) ** 2 <= (0.45 * n) ** 2
    truth = lens & (yy < c + rng.integers(-4, 5))
    img = np.full((n, n, 3), 250, np.uint8)  # white outside the lens, like the dataset
    img[lens] = (60, 55, 50)
    img[truth] = (120, 170, 235)
    img = np.clip(img.astype(int) + rng.integers(-6, 7, img.shape), 0, 255).astype(np.uint8)
    img[~lens] = 252
    return img, truth, lens


def _fit(rois: object) -> tuple[sky.SkyClassifier, list[np.ndarray], np.ndarray]:
    frames = [_fisheye(s) for s in range(4)]
    clf = sky.SkyClassifier(min_region=5, scale=1)
    clf.fit([f[0] for f in frames], [f[1] for f in frames], rois)
    return clf, [f[0] for f in frames], frames[0][2]


def test_auto_policy_is_remembered_and_used_by_default() -> None:
    clf, _, _ = _fit("auto")
    assert clf.roi_policy == "auto" and clf.roi_mask is None
    img, truth, lens = _fisheye(11)
    default = clf.predict(img)
    np.testing.assert_array_equal(default, clf.predict(img, roi="auto"))
    assert not default[~sky.lens_roi(img)].any()  # the white surround is never sky
    whole = clf.predict(img, roi=None)  # explicit None: the whole image, as before
    assert whole[~lens].mean() > 0.5  # white outside the lens looks like sky to a whole-image model
    assert (default == truth)[lens].mean() > 0.9


def test_stored_mask_policy_round_trips(tmp_path: Path) -> None:
    _, _, lens = _fisheye(0)
    clf, _, _ = _fit(lens)
    assert clf.roi_policy == "mask" and clf.roi_mask is not None
    np.testing.assert_array_equal(clf.roi_mask, lens)
    p = tmp_path / "m.npz"
    clf.save(p)
    back = sky.SkyClassifier.load(p)
    assert back.roi_policy == "mask"
    np.testing.assert_array_equal(back.roi_mask, lens)
    img, _, _ = _fisheye(5)
    np.testing.assert_array_equal(back.predict(img), clf.predict(img, roi=lens))
    np.testing.assert_array_equal(back.predict_regions(img).labels, clf.predict_regions(img, roi=lens).labels)
    with pytest.raises(InvalidInputError, match="stored ROI mask"):
        back.predict(np.zeros((32, 40, 3), np.uint8))


def test_identical_per_image_masks_count_as_one_and_differing_ones_as_none() -> None:
    _, _, lens = _fisheye(0)
    clf, _, _ = _fit([lens] * 4)
    assert clf.roi_policy == "mask"
    other = lens.copy()
    other[0:20, 0:20] = False
    clf2, _, _ = _fit([lens, other, lens, lens])
    assert clf2.roi_policy == "none" and clf2.roi_mask is None
    clf3, _, _ = _fit(None)
    assert clf3.roi_policy == "none"


def test_append_keeps_the_policy() -> None:
    clf, imgs, _ = _fit("auto")
    _, truth, _ = _fisheye(0)
    clf.fit(imgs[:1], [truth], None, append=True)
    assert clf.roi_policy == "auto"


def test_version_1_models_load_with_no_policy(tmp_path: Path) -> None:
    clf, _, _ = _fit("auto")
    p = tmp_path / "m.npz"
    clf.save(p)
    with np.load(p, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(arrays["header"].tobytes().decode())
    header["version"] = 1
    del header["roi_policy"]
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    old = tmp_path / "v1.npz"
    np.savez(old, **arrays)  # type: ignore[arg-type]
    assert sky.SkyClassifier.load(old).roi_policy == "none"
    for bad in ("lens", 3, "mask"):  # unknown policy, wrong type, "mask" without its member
        header["version"] = 2
        header["roi_policy"] = bad
        arrays["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
        np.savez(old, **arrays)  # type: ignore[arg-type]
        with pytest.raises(DatabaseError):
            sky.SkyClassifier.load(old)
