"""Threads, determinism, fork safety, panics and the error hierarchy."""

from __future__ import annotations

import multiprocessing as mp
import os
import subprocess
import sys

import numpy as np
import pytest

import chromaseg
from chromaseg import _core, color

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from threads_helpers import run_concurrently, ticks_during  # noqa: E402


@pytest.fixture(autouse=True)
def _restore_threads():  # type: ignore[no-untyped-def]
    yield
    chromaseg.set_num_threads(None)


def _all_kernels(img: np.ndarray, mask: np.ndarray) -> list[np.ndarray]:
    outs = [color.purity(img), color.saturation(img), color.luminance(img), color.high_intensity_mask(img)]
    outs.append(color.purity_display(img))
    for name in color.INVARIANTS:
        outs.append(color.invariant(img, name, mask))
    outs.append(color.invariant(img, "affine", mask, window=7))
    outs.append(color.exponential_transform(color.invariant(img, "affine", mask), mask=mask))
    return outs


@pytest.mark.parametrize("dtype", [np.uint8, np.float64])
def test_results_identical_for_any_thread_count(rng: np.random.Generator, dtype: type) -> None:
    img = rng.integers(0, 256, size=(301, 257, 3)).astype(np.uint8)  # > one task of rows
    if dtype is np.float64:
        img = img / 255.0
    mask = np.zeros(img.shape[:2], bool)
    mask[20:250, 30:200] = True
    chromaseg.set_num_threads(1)
    ref = _all_kernels(img, mask)
    for n in (2, 3, 8):
        chromaseg.set_num_threads(n)
        assert chromaseg.get_num_threads() == n
        for a, b in zip(ref, _all_kernels(img, mask)):
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)  # bit for bit


def test_set_num_threads_validation() -> None:
    for bad in (0, -1, 1.5, "2", True):
        with pytest.raises(chromaseg.InvalidInputError):
            chromaseg.set_num_threads(bad)  # type: ignore[arg-type]
    chromaseg.set_num_threads(None)
    assert chromaseg.get_num_threads() == int(os.environ.get("RAYON_NUM_THREADS", os.cpu_count() or 1))


def test_rayon_num_threads_environment() -> None:
    code = "import chromaseg; print(chromaseg.get_num_threads())"
    env = dict(os.environ, RAYON_NUM_THREADS="3")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "3"


def test_many_python_threads_at_once(rng: np.random.Generator) -> None:
    imgs = [rng.integers(0, 256, size=(120 + i, 90, 3)).astype(np.uint8) for i in range(8)]
    expected = [color.invariant(im, "c1c2c3") for im in imgs]
    results = run_concurrently(lambda k: [color.invariant(imgs[(k + j) % 8], "c1c2c3") for j in range(8)], 16)
    for k, outs in results.items():
        for j, out in enumerate(outs):  # type: ignore[arg-type]
            np.testing.assert_array_equal(out, expected[(k + j) % 8])


def test_kernels_release_the_interpreter(rng: np.random.Generator) -> None:
    # While a long kernel runs detached, another Python thread keeps running.
    img = rng.integers(0, 256, size=(1500, 1500, 3)).astype(np.uint8)
    assert ticks_during(lambda: color.invariant(img, "comprehensive", max_iter=5, tolerance=1e-12)) > 100


def _child(q: "mp.Queue[object]") -> None:
    img = np.full((200, 200, 3), 7, np.uint8)
    q.put(float(color.invariant(img, "chromaticity").sum()))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork()")
def test_fork_after_use_does_not_hang() -> None:
    # Use the pool in the parent first, with several threads alive.
    chromaseg.set_num_threads(2)
    color.invariant(np.zeros((500, 500, 3), np.uint8), "chromaticity")
    ctx = mp.get_context("fork")
    q: "mp.Queue[object]" = ctx.Queue()
    p = ctx.Process(target=_child, args=(q,))
    p.start()
    p.join(timeout=60)
    hung = p.is_alive()
    if hung:
        p.kill()
    assert not hung, "child process hung after fork"
    assert p.exitcode == 0
    assert q.get(timeout=5) == pytest.approx(200 * 200)


@pytest.mark.parametrize("in_worker", [False, True])
def test_rust_panic_becomes_internal_error(in_worker: bool) -> None:
    with pytest.raises(chromaseg.InternalError, match="deliberate panic"):
        _core._debug_panic(in_worker)
    # The pool is still usable afterwards.
    assert color.purity(np.full((3, 3, 3), 9, np.uint8)).sum() == 0


def test_error_hierarchy() -> None:
    assert issubclass(chromaseg.InvalidInputError, ValueError)
    assert issubclass(chromaseg.InvalidDtypeError, TypeError)
    assert issubclass(chromaseg.DecodeError, ValueError)
    assert issubclass(chromaseg.InternalError, RuntimeError)
    for cls in (chromaseg.InvalidInputError, chromaseg.InvalidDtypeError, chromaseg.DecodeError, chromaseg.InternalError):
        assert issubclass(cls, chromaseg.ChromasegError)


def test_error_messages_say_what_was_expected_and_what_came() -> None:
    with pytest.raises(chromaseg.InvalidInputError, match=r"expected 3 channels.*got 4"):
        color.purity(np.zeros((4, 4, 4), np.uint8))
    with pytest.raises(chromaseg.InvalidDtypeError, match=r"int32"):
        color.purity(np.zeros((4, 4, 3), np.int32))
    with pytest.raises(chromaseg.InvalidInputError, match=r"\[0, 1\].*1\.5"):
        color.purity(np.full((2, 2, 3), 1.5))
    with pytest.raises(chromaseg.InvalidInputError, match=r"finite|\[0, 1\]"):
        color.purity(np.full((2, 2, 3), np.nan))
    with pytest.raises(chromaseg.InvalidInputError, match=r"empty"):
        color.purity(np.zeros((0, 4, 3), np.uint8))
    with pytest.raises(chromaseg.InvalidInputError, match=r"mask.*\(4, 4\).*\(3, 4\)"):
        color.invariant(np.zeros((4, 4, 3), np.uint8), "greyworld", np.ones((3, 4), bool))
    with pytest.raises(chromaseg.InvalidInputError, match=r"channel_axis"):
        color.purity(np.zeros((4, 4, 3), np.uint8), channel_axis=5)
    with pytest.raises(chromaseg.InvalidInputError, match=r"cannot be converted"):
        color.purity([[1, 2], [3]])


@pytest.mark.parametrize("dtype", [">u2", ">f4", ">f8", "<u2"])
def test_non_native_byte_order(rng: np.random.Generator, dtype: str) -> None:
    base = rng.integers(0, 65535, size=(5, 7, 3)).astype(np.uint16)
    img = base.astype(dtype) if dtype.endswith("2") else (base / 65535).astype(dtype)
    native = img.astype(img.dtype.newbyteorder("="))
    np.testing.assert_array_equal(color.purity(img), color.purity(native))
    np.testing.assert_array_equal(color.invariant(img, "hsl"), color.invariant(native, "hsl"))


def test_read_only_and_broadcast_inputs() -> None:
    img = np.broadcast_to(np.array([200, 100, 50], np.uint8), (4, 6, 3))
    assert not img.flags.writeable
    np.testing.assert_allclose(color.purity(img), 0.75)


def test_huge_parameters_raise_instead_of_panicking() -> None:
    img = np.zeros((4, 4, 3), np.uint8)
    with pytest.raises((chromaseg.InvalidInputError, OverflowError)):
        color.invariant(img, "affine", window=2**70)
    with pytest.raises(chromaseg.InvalidInputError):
        color.invariant(img, "comprehensive", max_iter=0)
    # A window far larger than the image is fine: it is clipped at the border.
    out = color.invariant(img, "affine", window=2**31 + 1)
    assert np.isfinite(out).all()
