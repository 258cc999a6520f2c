"""The chromaseg command."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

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
