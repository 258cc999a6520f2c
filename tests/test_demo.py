"""chromaseg demo: the three pipelines, the page, and the page in a real
headless browser (Debian's chromium; skipped where none is installed)."""

from __future__ import annotations

import re
import shutil
import subprocess
from html import unescape
from pathlib import Path

import numpy as np
import pytest

from chromaseg import exposure, instrument, io
from chromaseg.cli import main
from chromaseg.cli import demo as demo_mod

pytest.importorskip("skimage")


@pytest.fixture(scope="module")
def page(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "--output", str(out)]) == 0
    return out


def test_demo_runs_the_three_pipelines(page: Path, capsys: pytest.CaptureFixture[str]) -> None:
    html = unescape((page / "index.html").read_text())
    for title in ("Surgical instruments", "two-exposure fusion", "Sky / not-sky", "Colour kernels"):
        assert title in html
    # The sources are said: real photos, or inputs made from them.
    assert "made from scikit-image's retina.jpg" in html and "made from scikit-image's astronaut.png" in html
    assert "rocket.jpg" in html and "parameters" in html and "ms</td>" in html
    srcs = re.findall(r"<img src='([^']+)'", html)
    assert len(srcs) >= 12 and all((page / s).is_file() for s in srcs)


def test_the_instrument_part_finds_the_painted_shaft(page: Path) -> None:
    _, shaft, _ = demo_mod.sample_instrument()
    mask = io.imread(page / "instrument" / "00_mask.png", mode="unchanged") == 255
    inter = np.count_nonzero(mask & shaft)
    union = np.count_nonzero(mask | shaft)
    assert inter / union > 0.8  # against the painted ground truth, not the pipeline
    np.testing.assert_array_equal(mask, instrument.segment(io.imread(page / "instrument" / "00_input.png")).mask)


def test_the_fusion_pair_is_two_ev_apart(page: Path) -> None:
    prim = io.imread(page / "fusion" / "primary.png").astype(np.float64) / 255
    sec = io.imread(page / "fusion" / "secondary.png").astype(np.float64) / 255

    def lin(x: np.ndarray) -> np.ndarray:  # the sRGB curve, IEC 61966-2-1
        return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)

    ok = (prim < 0.9) & (sec > 0.05)
    assert np.median(lin(prim[ok]) / lin(sec[ok])) == pytest.approx(4.0, rel=0.05)
    fused = io.imread(page / "fusion" / "fused.png")
    np.testing.assert_array_equal(fused, exposure.fuse(io.imread(page / "fusion" / "primary.png"),
                                                       io.imread(page / "fusion" / "secondary.png")).image)


def test_demo_on_the_users_files(tmp_path: Path) -> None:
    img, _, _ = demo_mod.sample_instrument()
    io.imwrite(tmp_path / "lap.png", img)
    prim, sec, _ = demo_mod.sample_pair()
    io.imwrite(tmp_path / "a.png", prim)
    io.imwrite(tmp_path / "b.png", sec)
    rk, rule, _ = demo_mod.sample_sky()
    io.imwrite(tmp_path / "sky.png", rk)
    io.imwrite(tmp_path / "rule.png", rule)
    model = tmp_path / "m.npz"
    assert main(["sky", "train", "--images", str(tmp_path / "sky.png"), "--masks", str(tmp_path / "rule.png"),
                 "--model", str(model), "--set", "invariant=null", "--set", "transform=null"]) == 0
    out = tmp_path / "out"
    assert main(["demo", "--output", str(out), "--instrument", str(tmp_path / "lap.png"),
                 "--pair", str(tmp_path / "a.png"), str(tmp_path / "b.png"),
                 "--sky", str(tmp_path / "sky.png"), "--model", str(model)]) == 0
    html = unescape((out / "index.html").read_text())
    assert html.count("your files") >= 3 and str(model) in html
    assert main(["demo", "--output", str(out), "--sky", str(tmp_path / "sky.png")]) == 2  # no --model


def _browser() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


def test_the_page_renders_its_images_in_a_headless_browser(page: Path, tmp_path: Path) -> None:
    exe = _browser()
    if exe is None:
        pytest.skip("no chromium installed (apt-get install chromium)")
    r = subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                        f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000", "--dump-dom",
                        (page / "index.html").as_uri()], capture_output=True, text=True, timeout=120)
    body = re.search(r"<body[^>]*data-images=\"(\d+)\"[^>]*data-rendered=\"(\d+)\"", r.stdout)
    assert body is not None, (r.returncode, r.stdout[:500], r.stderr[-2000:])
    n_images, n_rendered = int(body.group(1)), int(body.group(2))
    assert n_images >= 12 and n_rendered == n_images
    shot = tmp_path / "shot.png"
    subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                    f"--user-data-dir={tmp_path / 'profile2'}", f"--screenshot={shot}", "--window-size=1200,900",
                    (page / "index.html").as_uri()], capture_output=True, timeout=120)
    img = io.imread(shot)
    # The first images (retina photo: red) are on screen, not only text on white.
    red = (img[..., 0] > 150) & (img[..., 1] < 120) & (img[..., 2] < 120)
    assert red.mean() > 0.02
