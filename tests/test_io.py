"""Image I/O: decoding against OpenCV, encoding round trips, modes, errors."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

import chromaseg
from chromaseg.io import imread, imwrite


def _cv_rgb(path: Path) -> np.ndarray:
    a = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert a is not None
    if a.ndim == 3 and a.shape[2] == 3:
        return a[:, :, ::-1]
    if a.ndim == 3 and a.shape[2] == 4:
        return a[:, :, [2, 1, 0, 3]]
    return a


@pytest.mark.parametrize("name", ["coffee.png", "astronaut.png", "chelsea.png"])
def test_png_photos_match_opencv(skimage_photo_dir: Path, name: str) -> None:
    path = skimage_photo_dir / name
    ours = imread(path, mode="unchanged")
    np.testing.assert_array_equal(ours, _cv_rgb(path))
    assert ours.dtype == np.uint8 and ours.flags.c_contiguous


def test_jpeg_decodes_close_to_libjpeg(skimage_photo_dir: Path) -> None:
    path = skimage_photo_dir / "rocket.jpg"
    ours = imread(path).astype(int)
    ref = _cv_rgb(path).astype(int)
    assert ours.shape == ref.shape
    # Different IDCT and chroma upsampling: a few levels at most, and tiny on average.
    diff = np.abs(ours - ref)
    assert diff.mean() < 1.0 and np.percentile(diff, 99) <= 8


def test_tiff_decodes(tmp_path: Path, skimage_photo_dir: Path) -> None:
    photo = _cv_rgb(skimage_photo_dir / "astronaut.png")
    path = tmp_path / "astronaut.tif"
    cv2.imwrite(str(path), photo[:, :, ::-1])
    np.testing.assert_array_equal(imread(path), photo)


def test_unsupported_tiff_sample_format_is_a_clear_error(skimage_photo_dir: Path) -> None:
    # float64 samples: not one of the formats chromaseg reads.
    with pytest.raises(chromaseg.DecodeError, match="multipage_rgb.tif"):
        imread(skimage_photo_dir / "multipage_rgb.tif")


@pytest.mark.parametrize("channels", [1, 2, 3, 4])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_png_round_trip(tmp_path: Path, rng: np.random.Generator, channels: int, dtype: type) -> None:
    hi = np.iinfo(dtype).max
    a = rng.integers(0, hi, size=(13, 7, channels), endpoint=True).astype(dtype)
    if channels == 1:
        a = a[:, :, 0]
    p = tmp_path / "x.png"
    imwrite(p, a)
    back = imread(p, mode="unchanged")
    np.testing.assert_array_equal(back, a)
    assert back.dtype == dtype
    if channels != 2:  # OpenCV expands grey + alpha to BGRA
        # An independent decoder agrees on what we wrote.
        np.testing.assert_array_equal(_cv_rgb(p), a)


def test_sixteen_bit_written_by_opencv(tmp_path: Path, rng: np.random.Generator) -> None:
    a = rng.integers(0, 65535, size=(9, 11, 3), endpoint=True).astype(np.uint16)
    p = tmp_path / "cv16.png"
    cv2.imwrite(str(p), a[:, :, ::-1])
    np.testing.assert_array_equal(imread(p), a)
    t = tmp_path / "cv16.tif"
    cv2.imwrite(str(t), a[:, :, ::-1])
    np.testing.assert_array_equal(imread(t), a)


def test_modes(tmp_path: Path, rng: np.random.Generator) -> None:
    rgba = rng.integers(0, 255, size=(5, 6, 4), endpoint=True).astype(np.uint8)
    p = tmp_path / "rgba.png"
    imwrite(p, rgba)
    np.testing.assert_array_equal(imread(p), rgba[:, :, :3])  # alpha dropped
    y = imread(p, mode="gray")
    ref = np.floor(rgba[:, :, :3].astype(float) @ [0.299, 0.587, 0.114] + 0.5).astype(np.uint8)
    np.testing.assert_array_equal(y, ref)
    grey = rng.integers(0, 255, size=(4, 3), endpoint=True).astype(np.uint8)
    q = tmp_path / "grey.png"
    imwrite(q, grey)
    assert imread(q, mode="unchanged").shape == (4, 3)
    np.testing.assert_array_equal(imread(q), np.repeat(grey[:, :, None], 3, axis=2))
    np.testing.assert_array_equal(imread(q, mode="gray"), grey)


def test_bool_and_float_writes(tmp_path: Path) -> None:
    p = tmp_path / "m.png"
    imwrite(p, np.array([[True, False], [False, True]]))
    np.testing.assert_array_equal(imread(p, mode="unchanged"), [[255, 0], [0, 255]])
    imwrite(p, np.array([[0.0, 0.5, 1.0]]))
    np.testing.assert_array_equal(imread(p, mode="unchanged"), [[0, 128, 255]])
    with pytest.raises(chromaseg.InvalidInputError):
        imwrite(p, np.array([[0.0, 1.5]]))
    with pytest.raises(chromaseg.InvalidDtypeError):
        imwrite(p, np.zeros((2, 2), dtype=np.int32))
    with pytest.raises(chromaseg.InvalidInputError):
        imwrite(p, np.zeros((2, 2, 5), dtype=np.uint8))
    with pytest.raises(chromaseg.InvalidInputError):
        imwrite(p, np.zeros((0, 2, 3), dtype=np.uint8))


def test_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        imread(tmp_path / "missing.png")
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"this is not an image at all")
    with pytest.raises(chromaseg.DecodeError) as e:
        imread(junk)
    assert "junk.png" in str(e.value) and isinstance(e.value, ValueError)
    with pytest.raises(chromaseg.InvalidInputError):
        imread(junk, mode="bgr")  # type: ignore[arg-type]
    with pytest.raises(OSError):
        imread(tmp_path)  # a directory


@pytest.mark.parametrize("fraction", [0.1, 0.5, 0.9, 0.99])
def test_truncated_files_raise(tmp_path: Path, skimage_photo_dir: Path, fraction: float) -> None:
    tif = tmp_path / "full.tif"
    cv2.imwrite(str(tif), cv2.imread(str(skimage_photo_dir / "coffee.png")))
    for name, data in [
        ("coffee.png", (skimage_photo_dir / "coffee.png").read_bytes()),
        ("rocket.jpg", (skimage_photo_dir / "rocket.jpg").read_bytes()),
        ("coffee.tif", tif.read_bytes()),
    ]:
        cut = tmp_path / f"cut-{name}"
        cut.write_bytes(data[: int(len(data) * fraction)])
        with pytest.raises(chromaseg.DecodeError):
            imread(cut)
