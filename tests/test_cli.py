"""The chromaseg command."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import chromaseg
from chromaseg import color
from chromaseg.cli import main
from chromaseg.io import imread


def test_demo_writes_the_kernel_results(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["demo", "--output", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "purity" in out and "wrote 8 PNG files" in out
    img = imread(tmp_path / "input.png")
    pur = imread(tmp_path / "purity.png", mode="unchanged")
    expected = np.floor(color.purity(img).astype(np.float64) * 255 + 0.5).astype(np.uint8)
    np.testing.assert_array_equal(pur, expected)
    high = imread(tmp_path / "high_intensity.png", mode="unchanged")
    np.testing.assert_array_equal(high == 255, color.high_intensity_mask(img))


def test_demo_on_a_given_image(tmp_path: Path) -> None:
    src = tmp_path / "in.png"
    chromaseg.io.imwrite(src, np.dstack([np.full((10, 12), v, np.uint8) for v in (200, 50, 50)]))
    assert main(["demo", "--image", str(src), "--output", str(tmp_path / "o")]) == 0
    assert np.all(imread(tmp_path / "o" / "purity.png", mode="unchanged") == 191)  # 1 - 50/200


def test_console_script_is_installed() -> None:
    r = subprocess.run([sys.executable, "-m", "chromaseg.cli", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and chromaseg.__version__ in r.stdout


# --------------------------------------------------------------------------- issue 13, item 9: no tracebacks


def _run(*argv: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """The console command in a subprocess, as a user runs it."""
    return subprocess.run([sys.executable, "-m", "chromaseg.cli", *argv], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def _one_line_error(r: subprocess.CompletedProcess[str], status: int | None = None) -> str:
    assert r.returncode != 0, r
    if status is not None:
        assert r.returncode == status, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    # argparse prints its usage line before the one-line error
    errors = [ln for ln in lines if not ln.startswith(("usage:", " "))]
    assert len(errors) == 1, r.stderr
    return errors[0]


def _frame(path: Path, shape: tuple[int, ...] = (40, 50, 3), seed: int = 0) -> Path:
    chromaseg.io.imwrite(path, np.random.default_rng(seed).integers(0, 256, shape).astype(np.uint8))
    return path


@pytest.mark.parametrize("n", ["0", "-1", "100000", "2.5", "many"])
def test_threads_out_of_bounds_is_a_usage_error(n: str, tmp_path: Path) -> None:
    r = _run("--threads", n, "demo", "--output", str(tmp_path))
    line = _one_line_error(r, 2)
    assert "--threads" in line and (n in line or "integer" in line)


def test_threads_maximum_is_four_per_core() -> None:
    from chromaseg.cli import max_threads

    assert max_threads() == min(1024, max(4, 4 * (os.cpu_count() or 1)))


@pytest.mark.parametrize("kind", ["missing", "directory", "corrupt", "empty", "devnull"])
def test_demo_image_that_cannot_be_read(kind: str, tmp_path: Path) -> None:
    path = {"missing": tmp_path / "nope.png", "directory": tmp_path, "devnull": Path(os.devnull),
            "corrupt": tmp_path / "bad.png", "empty": tmp_path / "empty.png"}[kind]
    if kind == "corrupt":
        path.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(200)))
    elif kind == "empty":
        path.write_bytes(b"")
    r = _run("demo", "--image", str(path), "--output", str(tmp_path / "out"))
    line = _one_line_error(r, 1)
    assert line.startswith("chromaseg demo: ") and str(path) in line


def test_imread_decoding_limits_apply_to_cli_readers(tmp_path: Path) -> None:
    # issue 13, reproducer 1: a 100-byte PNG claiming 100000 x 100000 RGB.
    import inspect
    import struct
    import zlib

    def chunk(t: bytes, d: bytes) -> bytes:
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))

    if "max_pixels" not in inspect.signature(chromaseg.io.imread).parameters:
        pytest.skip("io.imread has no decoding limits yet (issue 13, deliver item 1, another branch)")
    bomb = tmp_path / "h.png"
    bomb.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 100000, 100000, 8, 2, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(bytes(16))) + chunk(b"IEND", b""))
    for argv in (["demo", "--image", str(bomb), "--output", str(tmp_path / "d")],
                 ["instrument", str(bomb), "--output", str(tmp_path / "i")]):
        r = _run(*argv)
        assert r.returncode == 1 and "Traceback" not in r.stderr and str(bomb) in r.stderr, r.stderr


@pytest.mark.parametrize("cmd", ["demo", "instrument", "fuse"])
@pytest.mark.parametrize("where", ["existing-file", "uncreatable"])
def test_output_that_cannot_be_a_folder(cmd: str, where: str, tmp_path: Path) -> None:
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    out = blocker if where == "existing-file" else blocker / "sub" / "out"
    img = str(_frame(tmp_path / "a.png"))
    argv = {"demo": ["demo"], "instrument": ["instrument", img],
            "fuse": ["fuse", "--primary", img, "--secondary", img]}[cmd]
    line = _one_line_error(_run(*argv, "--output", str(out)), 1)
    assert str(out) in line or str(blocker) in line
    assert blocker.read_text() == "x"


@pytest.mark.parametrize("value", ["nan", "-1", "inf", "2", "-inf", "x"])
def test_fuse_skip_below_out_of_range(value: str, tmp_path: Path) -> None:
    img = str(_frame(tmp_path / "a.png"))
    line = _one_line_error(_run("fuse", "--primary", img, "--secondary", img, "--skip-below", value,
                                "--output", str(tmp_path / "o")), 2)
    assert "--skip-below" in line


def test_instrument_on_a_1x1_image(tmp_path: Path) -> None:
    img = str(_frame(tmp_path / "one.png", (1, 1, 3)))
    line = _one_line_error(_run("instrument", img, "--output", str(tmp_path / "o")), 1)
    assert "one.png" in line and "image" in line
    assert not (tmp_path / "o" / "one_mask.png").exists()


def test_instrument_track_with_frames_of_different_sizes(tmp_path: Path) -> None:
    # A grey bar entering from the left on a reddish background, at two sizes.
    paths = []
    for i, (h, w) in enumerate([(60, 80), (60, 80), (30, 40), (60, 80)]):
        img = np.zeros((h, w, 3), np.uint8)
        img[:] = (180, 60, 50)
        img[h // 3: h // 3 + h // 6, : w // 2] = 128
        paths.append(tmp_path / f"f{i}.png")
        chromaseg.io.imwrite(paths[-1], img)
    out = tmp_path / "o"
    assert main(["instrument", "--track", *map(str, paths), "--output", str(out), "--quiet"]) == 0
    rows = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert [r["key"] for r in rows] == ["f0", "f1", "f2", "f3"]
    assert all("error" not in r for r in rows)
    assert imread(out / "f2_mask.png", mode="unchanged").shape == (30, 40)


def test_sky_train_unknown_setting(tmp_path: Path) -> None:
    img = str(_frame(tmp_path / "a.png"))
    mask = tmp_path / "m.png"
    chromaseg.io.imwrite(mask, np.zeros((40, 50), bool))
    for setting in ("anything=1", "q=[1,2]", "min_size=\"big\""):
        r = _run("sky", "train", "--images", img, "--masks", str(mask), "--model", str(tmp_path / "m.npz"),
                 "--set", setting)
        line = _one_line_error(r)
        assert line.startswith("chromaseg sky train: "), line
        assert r.returncode in (1, 2)
    assert not (tmp_path / "m.npz").exists()


def test_bad_set_for_instrument_and_fuse(tmp_path: Path) -> None:
    img = str(_frame(tmp_path / "a.png"))
    assert "unknown" in _one_line_error(_run("instrument", img, "--set", "nope=1", "--output", str(tmp_path / "o")), 2)
    assert "--set" in _one_line_error(_run("fuse", "--primary", img, "--secondary", img, "--set", "novalue",
                                           "--output", str(tmp_path / "o")), 2)


def test_missing_input_and_empty_glob(tmp_path: Path) -> None:
    line = _one_line_error(_run("instrument", str(tmp_path / "gone.png"), "--output", str(tmp_path / "o")), 1)
    assert "gone.png" in line
    line = _one_line_error(_run("sky", "classify", str(tmp_path / "*.jpg"), "--model", "x.npz"), 1)
    assert "x.npz" in line


def test_sky_model_that_is_not_a_model(tmp_path: Path) -> None:
    bad = tmp_path / "m.npz"
    bad.write_bytes(b"not a zip")
    img = str(_frame(tmp_path / "a.png"))
    line = _one_line_error(_run("sky", "classify", img, "--model", str(bad), "--output", str(tmp_path / "o")), 1)
    assert "m.npz" in line


def test_internal_errors_are_one_line_too(monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    import chromaseg.cli as cli

    def broken(args: object) -> int:
        raise IndexError("a bug")

    monkeypatch.setattr(cli.pipelines, "instrument_cmd", broken)  # the parser is built by main, after this
    monkeypatch.delenv("CHROMASEG_DEBUG", raising=False)
    assert cli.main(["instrument", "x.png"]) == 70
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "internal error: IndexError: a bug" in err[0]


def test_instrument_writes_rows_and_atomic_outputs(tmp_path: Path) -> None:
    paths = [str(_frame(tmp_path / f"f{i}.png", seed=i)) for i in range(3)]
    out = tmp_path / "o"
    assert main(["instrument", *paths, "--output", str(out), "--quiet"]) == 0
    rows = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert [r["key"] for r in rows] == ["f0", "f1", "f2"] and [r["source"] for r in rows] == paths
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted([f"f{i}_{s}.png" for i in range(3) for s in ("mask", "overlay")]
                           + ["results.json", "results.jsonl"])
    assert json.loads((out / "results.json").read_text()) == rows
    from chromaseg import instrument

    ref = instrument.segment(imread(paths[1]))
    np.testing.assert_array_equal(imread(out / "f1_mask.png", mode="unchanged") == 255, ref.mask)
    assert rows[1]["found"] == ref.found and rows[1]["area"] == int(ref.mask.sum())


def test_gnss_command_is_wired() -> None:
    r = _run("gnss", "--help")
    assert r.returncode == 0 and "--nmea" in r.stdout
    r = _run("gnss", "--images", "none.png", "--model", "none.npz", "--nmea", "none.nmea")
    out = (r.stdout + r.stderr).strip().splitlines()
    assert r.returncode != 0 and "Traceback" not in r.stderr and len(out) == 1 and "none.npz" in out[0]


def test_sky_classify_uses_the_models_roi_rule_by_default(tmp_path: Path) -> None:
    # Sky (blue) above, ground below; the model is trained with a mask ROI that leaves out
    # the right quarter, and remembers it: classify without --roi leaves that quarter False,
    # --roi none classifies it (its top is sky).
    h, w = 96, 96
    rng = np.random.default_rng(4)
    img = np.zeros((h, w, 3), np.uint8)
    img[: h // 2] = (70, 120, 210)
    img[h // 2:] = (110, 80, 50)
    img = np.clip(img + rng.integers(-6, 7, img.shape), 0, 255).astype(np.uint8)
    sky_truth = np.zeros((h, w), bool)
    sky_truth[: h // 2] = True
    roi = np.zeros((h, w), bool)
    roi[:, :72] = True
    for name, arr in (("f.png", img), ("m.png", sky_truth), ("roi.png", roi)):
        chromaseg.io.imwrite(tmp_path / name, arr)
    model = tmp_path / "m.npz"
    assert main(["sky", "train", "--images", str(tmp_path / "f.png"), "--masks", str(tmp_path / "m.png"),
                 "--model", str(model), "--roi", str(tmp_path / "roi.png"), "--set", "invariant=null",
                 "--set", "transform=null", "--set", "min_region=50"]) == 0
    assert chromaseg.sky.SkyClassifier.load(model).roi_policy == "mask"
    got = {}
    for label, extra in (("default", []), ("none", ["--roi", "none"])):
        out = tmp_path / label
        assert main(["sky", "classify", str(tmp_path / "f.png"), "--model", str(model), "--output", str(out),
                     "--quiet", *extra]) == 0
        got[label] = imread(out / "f_sky.png", mode="unchanged") == 255
    assert not got["default"][:, 72:].any()
    assert (got["default"] == sky_truth)[:, :72].mean() > 0.95
    assert got["none"][: h // 2, 72:].mean() > 0.9  # without the model's mask the quarter is classified
