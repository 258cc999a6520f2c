"""``chromaseg demo``: the three pipelines on real photos, and an HTML page.

Without arguments it runs

- the **instrument** pipeline on scikit-image's ``retina.jpg`` (a real
  fundus photograph: a reddish tissue in a circular field of view, as an
  endoscope sees it) into which a grey, shaded instrument shaft is painted —
  no package ships a laparoscopy photo, so this input is *made* from a real
  one, and the output says so;
- **exposure fusion** on a pair made from ``astronaut.png``: the photo
  itself is the secondary camera's frame, the primary is the same scene 2 EV
  brighter (linear sRGB × 4, clipped), as a camera set 2 EV above the other
  sees it;
- **sky classification** on ``rocket.jpg`` (a real upward-looking photo of a
  launch pad at dusk): a model learnt on the left half, with a sky mask made
  by a colour rule (blue dominant: B > R + 15 and B > G), classifies the
  whole photo; the agreement with the rule on the unseen right half is
  reported;
- the **colour kernels** on ``coffee.png`` (or ``--image``), as before,

and writes ``index.html`` with each input, its result as an overlay, the
timings and the parameters. ``--instrument FILES``, ``--pair A B`` and
``--sky FILES --model M`` run the pipelines on the user's own files instead.
"""

from __future__ import annotations

import argparse
import dataclasses
import html
import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__, batch, color, get_num_threads
from ..errors import InvalidInputError
from . import _common as c

__all__ = ["Item", "Section", "sample_instrument", "sample_pair", "sample_sky", "run_demo", "write_html"]


@dataclass(frozen=True)
class Item:
    """One demo case: named images (file names relative to the page),
    timings in seconds, parameters and result figures."""

    title: str
    images: tuple[tuple[str, str], ...]
    timings: tuple[tuple[str, float], ...]
    figures: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class Section:
    """One pipeline's part of the page."""

    title: str
    source: str
    params: dict[str, Any]
    items: tuple[Item, ...] = ()
    notes: tuple[str, ...] = field(default_factory=tuple)


def _skimage_data() -> Any:
    try:
        import skimage.data
    except ImportError as e:
        raise InvalidInputError(
            "chromaseg demo: the sample photos come with scikit-image; install the demo extra "
            "(pip install 'chromaseg[demo]') or give your own files (--instrument, --pair, --sky/--model, --image)"
        ) from e
    return skimage.data


def _photo(name: str) -> np.ndarray:
    """A photo of scikit-image's wheel, read with chromaseg's own reader."""
    data = _skimage_data()
    return c.read_image(Path(os.path.dirname(data.__file__)) / name)


def _srgb_to_linear(u: np.ndarray) -> np.ndarray:
    x = u.astype(np.float64) / 255.0
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def _linear_to_srgb(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    y = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
    return np.floor(y * 255 + 0.5).astype(np.uint8)


def sample_instrument() -> tuple[np.ndarray, np.ndarray, str]:
    """The instrument demo's input: retina.jpg at 1/3 scale (471 x 471)
    with a grey shaft painted in from the lower right, and the shaft's mask.

    The shaft is grey (R = G = B up to 2 %), shaded like a cylinder
    (110 + 70 cos(πu/2) across its width u in [-1, 1]) with a specular
    stripe, and drawn only inside the field of view (pixels whose maximum
    channel exceeds 20).
    """
    r = _photo("retina.jpg")[::3, ::3].copy()
    h, w = r.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    p0 = np.array([h * 0.95, w * 0.98])
    p1 = np.array([h * 0.45, w * 0.50])
    length = float(np.linalg.norm(p1 - p0))
    d = (p1 - p0) / length
    n = np.array([-d[1], d[0]])
    along = (yy - p0[0]) * d[0] + (xx - p0[1]) * d[1]
    across = (yy - p0[0]) * n[0] + (xx - p0[1]) * n[1]
    half = 0.045 * w
    shaft = (along < length) & (np.abs(across) < half) & (r.max(axis=2) > 20)
    u = np.clip(across / half, -1.0, 1.0)
    shade = 110 + 70 * np.cos(u * np.pi / 2) + 40 * np.exp(-(((u - 0.3) / 0.12) ** 2))
    grey = np.clip(shade[..., None] * np.array([1.0, 1.0, 1.02]), 0, 255)
    img = r.copy()
    img[shaft] = grey[shaft].astype(np.uint8)
    return img, shaft, ("made from scikit-image's retina.jpg (a real fundus photo: reddish tissue in a circular "
                        "field of view) with a synthetic grey instrument shaft painted in; no package ships a "
                        "laparoscopy photo")


def sample_pair() -> tuple[np.ndarray, np.ndarray, str]:
    """The fusion demo's pair from astronaut.png at 1/2 scale: (primary,
    secondary) = (the photo 2 EV brighter, clipped; the photo)."""
    a = _photo("astronaut.png")[::2, ::2].copy()
    primary = _linear_to_srgb(_srgb_to_linear(a) * 4.0)
    return primary, a, ("made from scikit-image's astronaut.png: the photo is the secondary camera's frame, the "
                        "primary is the same scene 2 EV brighter (linear sRGB x 4, clipped to 255)")


def sample_sky() -> tuple[np.ndarray, np.ndarray, str]:
    """The sky demo's photo (rocket.jpg, 640 x 427) and its rule mask
    (B > R + 15 and B > G)."""
    rk = _photo("rocket.jpg")
    r, g, b = (rk[..., i].astype(np.int32) for i in range(3))
    rule = (b > r + 15) & (b > g)
    return rk, rule, ("scikit-image's rocket.jpg (a real photo of a launch pad against the dusk sky); the "
                      "training mask is made by a colour rule (B > R + 15 and B > G), the model learns from the "
                      "left half and classifies the whole photo")


def _tint(img: np.ndarray, mask: np.ndarray, rgb: tuple[int, int, int], alpha: float = 0.45) -> np.ndarray:
    out = img.astype(np.float64).copy()
    out[mask] = (1 - alpha) * out[mask] + alpha * np.array(rgb, np.float64)
    return np.floor(out + 0.5).astype(np.uint8)


def _params(p: Any) -> dict[str, Any]:
    if dataclasses.is_dataclass(p) and not isinstance(p, type):
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(p).items()}
    return dict(p)


class _Writer:
    def __init__(self, out: Path, folder: str) -> None:
        self.out, self.folder = out, folder
        (out / folder).mkdir(parents=True, exist_ok=True)
        self.n = 0

    def __call__(self, name: str, img: Any) -> str:
        rel = f"{self.folder}/{name}"
        batch.write_png(self.out / rel, img)
        self.n += 1
        return rel


def _timed(f: Callable[..., Any], *a: Any, **k: Any) -> tuple[Any, float]:
    t = time.perf_counter()
    r = f(*a, **k)
    return r, time.perf_counter() - t


def instrument_section(out: Path, files: Sequence[str] | None) -> Section:
    """Run :func:`chromaseg.instrument.segment` on ``files`` or the sample."""
    from .. import instrument

    w = _Writer(out, "instrument")
    cases: list[tuple[str, np.ndarray]] = []
    if files:
        for p in batch.expand_inputs(files):
            cases.append((str(p), c.read_image(p)))
        source = "your files: " + ", ".join(n for n, _ in cases)
    else:
        img, _, source = sample_instrument()
        cases.append(("retina.jpg + painted instrument", img))
    items = []
    for i, (name, img) in enumerate(cases):
        res, dt = _timed(instrument.segment, img, instrument.DEFAULT)
        stem = f"{i:02d}"
        ims = (("input", w(f"{stem}_input.png", img)), ("overlay", w(f"{stem}_overlay.png", instrument.overlay(img, res))),
               ("mask", w(f"{stem}_mask.png", res.mask)))
        figs = (("found", str(res.found)), ("area (pixels)", str(int(res.mask.sum()))),
                ("candidates", str(len(res.candidates))),
                ("thresholds", ", ".join(map(str, res.thresholds))),
                ("edge-line confidence", "-" if res.lines is None else f"{res.lines.confidence:.2f}"))
        items.append(Item(name, ims, (("total", dt),) + tuple(res.timings.items()), figs))
    return Section("Surgical instruments (grey regions, Doignon et al.)", source, _params(instrument.DEFAULT),
                   tuple(items))


def fusion_section(out: Path, pair: Sequence[str] | None) -> Section:
    """Run :func:`chromaseg.exposure.fuse` on ``pair`` or the sample."""
    from .. import exposure

    w = _Writer(out, "fusion")
    if pair:
        prim, sec = c.read_image(pair[0]), c.read_image(pair[1])
        source = f"your files: primary {pair[0]}, secondary {pair[1]}"
        title = Path(pair[0]).name
    else:
        prim, sec, source = sample_pair()
        title = "astronaut.png, primary 2 EV above"
    res, dt = _timed(exposure.fuse, prim, sec, exposure.DEFAULT)
    sat = res.saturation.mask
    ims = (("primary", w("primary.png", prim)), ("secondary", w("secondary.png", sec)),
           ("saturation (red over the primary)", w("saturation_overlay.png", _tint(prim, sat, (255, 0, 0)))),
           ("fused", w("fused.png", res.image)))
    figs = (("restored", str(res.restored)), ("saturated", f"{100 * res.saturation.fraction:.1f} %"),
            ("estimated gain", f"{res.ratio:.3f}"))
    item = Item(title, ims, (("total", dt),) + tuple(res.timings.items()), figs)
    return Section("Saturation and two-exposure fusion (Kim & Kim)", source, _params(exposure.DEFAULT), (item,))


SKY_DEMO_SETTINGS: dict[str, Any] = {"invariant": None, "transform": None, "q": 256.0}


def sky_section(out: Path, files: Sequence[str] | None, model: str | None) -> Section:
    """Classify ``files`` with ``model``, or learn on half the sample and
    classify it whole."""
    from .. import sky

    w = _Writer(out, "sky")
    notes: list[str] = []
    cases: list[tuple[str, np.ndarray, np.ndarray | None]]
    if files:
        if not model:
            raise c.UsageError("--sky needs --model M (a model written by chromaseg sky train)")
        clf = sky.SkyClassifier.load(model)
        cases = [(str(p), c.read_image(p), None) for p in batch.expand_inputs(files)]
        source = f"your files with the model {model}"
        t_fit = 0.0
    else:
        rk, rule, source = sample_sky()
        half = rk.shape[1] // 2
        clf = sky.SkyClassifier(**SKY_DEMO_SETTINGS)
        _, t_fit = _timed(clf.fit, [rk[:, :half]], [rule[:, :half]], None)
        cases = [("rocket.jpg", rk, rule)]
    items = []
    for i, (name, img, rule_mask) in enumerate(cases):
        pred, dt = _timed(clf.predict, img)
        ims = [("input", w(f"{i:02d}_input.png", img)),
               ("sky (blue) / not sky (orange)",
                w(f"{i:02d}_overlay.png", _tint(_tint(img, pred, (40, 120, 255), 0.5), ~pred, (255, 140, 0), 0.35)))]
        figs = [("sky fraction", f"{100 * pred.mean():.1f} %")]
        timings = [("predict", dt)]
        if rule_mask is not None:
            half = img.shape[1] // 2
            agree = float((pred == rule_mask)[:, half:].mean())
            ims.insert(1, ("training mask (colour rule; left half learnt)", w(f"{i:02d}_rule.png", rule_mask)))
            figs.append(("agreement with the rule on the unseen right half", f"{100 * agree:.1f} %"))
            timings.insert(0, ("fit (left half)", t_fit))
            notes.append(f"the model learnt {len(clf.database)} regions ({clf.database.n_sky} sky)")
        items.append(Item(name, tuple(ims), tuple(timings), tuple(figs)))
    params = {"descriptor": clf.descriptor, **{k: v for k, v in clf.settings().items()
                                                if isinstance(v, (int, float, str, bool, type(None)))}}
    return Section("Sky / not-sky classification (El Merabet et al.)", source, params, tuple(items), tuple(notes))


KERNEL_FILES = ("input.png", "purity.png", "saturation.png", "luminance.png", "high_intensity.png",
                "purity_display.png", "affine_et.png", "c1c2c3.png")


def kernels_section(out: Path, image: str | None) -> Section:
    """The colour kernels on ``image`` or coffee.png; the 8 PNG files go to
    ``out`` itself (as the demo wrote them before the pipelines)."""
    if image:
        img, source = c.read_image(image), f"your file {image}"
    else:
        img, source = _photo("coffee.png"), "scikit-image's coffee.png (a real photo)"
    timings: list[tuple[str, float]] = []

    def timed(name: str, f: Callable[..., Any], *a: Any) -> Any:
        r, dt = _timed(f, *a)
        timings.append((name, dt))
        return r

    pur = timed("purity", color.purity, img)
    sat = timed("saturation", color.saturation, img)
    lum = timed("luminance", color.luminance, img)
    high = timed("high_intensity_mask", color.high_intensity_mask, img)
    disp = timed("purity_display", color.purity_display, img)
    affine = timed("invariant affine", color.invariant, img, "affine")
    simplified = timed("exponential_transform", color.exponential_transform, affine)
    c1 = timed("invariant c1c2c3", color.invariant, img, "c1c2c3")
    results = dict(zip(KERNEL_FILES, (img, c.to_u8(pur, 0, 1), c.to_u8(sat, 0, 1), c.to_u8(lum, 0, 1), high,
                                      np.concatenate([img, disp], axis=1), c.to_u8(simplified, 0, 255),
                                      c.to_u8(c1, 0, np.pi / 2))))
    for name, arr in results.items():
        batch.write_png(out / name, arr)
    grey = pur < 0.2
    figs = (("mean purity", f"{pur.mean():.3f}"), ("nearly grey (S' < 0.2)", f"{100 * grey.mean():.1f} %"),
            ("high-intensity pixels", f"{100 * high.mean():.2f} %"))
    item = Item(Path(image).name if image else "coffee.png",
                tuple((n[:-4], n) for n in ("input.png", "purity.png", "high_intensity.png", "affine_et.png")),
                tuple(timings), figs)
    return Section("Colour kernels", source, {}, (item,))


def run_demo(out: Path, *, image: str | None = None, instrument_files: Sequence[str] | None = None,
             pair: Sequence[str] | None = None, sky_files: Sequence[str] | None = None,
             model: str | None = None, log: Callable[[str], None] = print) -> list[Section]:
    """Run every part of the demo into ``out``; print a summary per part."""
    if out.exists() and not out.is_dir():
        raise InvalidInputError(f"--output {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InvalidInputError(f"--output {out}: cannot create the folder ({e.strerror or e})") from e
    if model and not sky_files:
        raise c.UsageError("--model is used with --sky FILES")
    log(f"chromaseg {__version__} demo, {get_num_threads()} threads, results in {out}/")
    sections = []
    for run in (lambda: instrument_section(out, instrument_files), lambda: fusion_section(out, pair),
                lambda: sky_section(out, sky_files, model), lambda: kernels_section(out, image)):
        s = run()
        sections.append(s)
        log(f"{s.title}")
        log(f"  input: {s.source}")
        for note in s.notes:
            log(f"  {note}")
        for it in s.items:
            log(f"  {it.title}: " + "; ".join(f"{k} {v}" for k, v in it.figures))
            log("  timings (ms): " + ", ".join(f"{k} {1e3 * v:.1f}" for k, v in it.timings))
    kern = sections[-1]
    pur = kern.items[0].figures
    log(f"  purity: mean {pur[0][1]}; {pur[1][1]} of pixels nearly grey (S' < 0.2)")
    log(f"  wrote {len(KERNEL_FILES)} PNG files to {out}/: " + ", ".join(KERNEL_FILES))
    write_html(out / "index.html", sections)
    log(f"open {out / 'index.html'} to see the inputs, overlays, timings and parameters")
    return sections


_CSS = """
body{font-family:system-ui,sans-serif;margin:2em;max-width:1300px;color:#222}
h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
.row{display:flex;flex-wrap:wrap;gap:12px}
figure{margin:0} figure img{max-width:300px;max-height:300px;border:1px solid #ddd;display:block}
figcaption{font-size:.85em;color:#555} table{border-collapse:collapse;margin:.5em 0}
td,th{border:1px solid #ddd;padding:2px 8px;font-size:.85em;text-align:left} .src{font-style:italic}
details{margin:.5em 0}
"""

_SCRIPT = """
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  document.body.setAttribute('data-images', String(imgs.length));
  document.body.setAttribute('data-rendered',
    String(imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length));
});
"""


def write_html(path: Path, sections: Sequence[Section]) -> None:
    """Write the demo page (atomically): per section the source, each
    item's images, figures and timings, and the parameters."""
    e = html.escape
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>chromaseg {e(__version__)} demo"
             f"</title><style>{_CSS}</style><script>{_SCRIPT}</script></head><body>",
             f"<h1>chromaseg {e(__version__)} demo</h1>",
             "<p>The three pipelines chromaseg exists for, on real photos shipped by scikit-image or on inputs made "
             "from them (each section says which), or on your own files.</p>"]
    for s in sections:
        parts.append(f"<section><h2>{e(s.title)}</h2><p class='src'>Input: {e(s.source)}</p>")
        for note in s.notes:
            parts.append(f"<p>{e(note)}</p>")
        for it in s.items:
            parts.append(f"<h3>{e(it.title)}</h3><div class='row'>")
            for cap, rel in it.images:
                parts.append(f"<figure><img src='{e(rel)}' alt='{e(cap)}'><figcaption>{e(cap)}</figcaption></figure>")
            parts.append("</div><table>")
            parts.extend(f"<tr><th>{e(k)}</th><td>{e(v)}</td></tr>" for k, v in it.figures)
            parts.extend(f"<tr><th>time: {e(k)}</th><td>{1e3 * v:.1f} ms</td></tr>" for k, v in it.timings)
            parts.append("</table>")
        if s.params:
            parts.append("<details><summary>parameters</summary><table>")
            parts.extend(f"<tr><th>{e(k)}</th><td>{e(json.dumps(v, default=str))}</td></tr>"
                         for k, v in s.params.items())
            parts.append("</table></details>")
        parts.append("</section>")
    parts.append("</body></html>\n")
    batch.write_text(path, "\n".join(parts))


def demo_cmd(args: argparse.Namespace) -> int:
    """``chromaseg demo``."""
    run_demo(Path(args.output), image=args.image, instrument_files=args.instrument, pair=args.pair,
             sky_files=args.sky, model=args.model)
    return 0


def add_parser(sub: Any) -> None:
    """Add ``demo`` to the subcommands."""
    d = sub.add_parser("demo", help="run the instrument, fusion and sky pipelines and the colour kernels on real "
                                    "photos; write index.html")
    d.add_argument("--image", help="photo for the colour kernels (default: coffee.png shipped with scikit-image)")
    d.add_argument("--instrument", nargs="+", metavar="FILE", help="your laparoscopy frames for the instrument part")
    d.add_argument("--pair", nargs=2, metavar=("PRIMARY", "SECONDARY"), help="your exposure pair for fusion")
    d.add_argument("--sky", nargs="+", metavar="FILE", help="your upward frames for the sky part (with --model)")
    d.add_argument("--model", help="sky model for --sky (from chromaseg sky train)")
    d.add_argument("--output", default="chromaseg-demo", help="output folder (default: ./chromaseg-demo)")
    d.set_defaults(func=demo_cmd)
