#!/usr/bin/env python3
"""Time chromaseg's colour kernels against numpy and OpenCV equivalents.

Everything runs in ONE process on the SAME images: for every kernel and
size, chromaseg, the numpy transcription, the OpenCV equivalent (when there
is one) and a plain ``copy()`` of the kernel's input are timed in
interleaved rounds (each round calls every implementation once, in an order
rotated from round to round), so load changes on a shared machine hit all of
them alike. Each reported figure is the median over ``--repeats`` rounds,
after warm-up; a round makes enough calls to last >= 2 ms, and the per-call
time is reported. The garbage collector is off while timing.

All implementations allocate their outputs (chromaseg's Python API has no
``out=``), so allocation is part of every figure here, unlike in the Rust
criterion benches (benches/color.rs), which use the ``_into`` forms.

Threads: chromaseg uses its own rayon pool (``--threads`` or
RAYON_NUM_THREADS, default one per core); OpenCV its own pool (``--threads``
sets it too, for a like-for-like comparison); numpy runs single-threaded.
OPENBLAS_* / OMP_* environment variables do not matter here: none of these
kernels goes through BLAS (the only candidate, numpy's luminance matmul with
a 3-element inner dimension, is memory-bound and was measured to be the same
with OPENBLAS_NUM_THREADS=1 and 2).

The OpenCV column is the NEAREST OpenCV operation, not always the same
result (listed under the table): e.g. cvtColor RGB2HSV for purity, whose S
channel is exactly 255 (1 - min/max) but quantised to uint8 and computed
together with H and V.

Images: a real 640x480 EndoVis'15 frame from ../shared/data (resized with
cv2.INTER_LINEAR for other sizes), else scikit-image's astronaut / coffee
photos resized. Nothing derived from the shared data is written anywhere
except the timing table (--markdown).

Usage:
    . .venv/bin/activate
    python benches/compare_peers.py                       # all kernels, 640x480 + 1920x1080
    python benches/compare_peers.py --repeats 5           # quick check
    python benches/compare_peers.py --kernels purity,hsl,invariants --sizes 1920x1080
    python benches/compare_peers.py --threads 1 --markdown /tmp/peers.md
    python benches/compare_peers.py --check               # also verify numpy peers agree
"""

from __future__ import annotations

import argparse
import functools
import gc
import math
import os
import platform
import shlex
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

try:
    import chromaseg
    import chromaseg.color as cc

    CHROMASEG_ERROR: str | None = None
except ImportError as exc:  # the package may not be built yet
    chromaseg = None  # type: ignore[assignment]
    cc = None  # type: ignore[assignment]
    CHROMASEG_ERROR = repr(exc)

REPO = Path(__file__).resolve().parents[1]
DEFAULT_DATA = REPO.parent / "shared" / "data"
ENDOVIS = Path("instrument") / "endovis15_rigid" / "images"

INVARIANTS: tuple[str, ...] = (
    "affine", "greyworld", "rgb_rank", "ccci", "maxrgb", "chromaticity", "comprehensive", "c1c2c3",
    "m1m2m3", "l1l2l3", "l4l5l6", "c4c5c6", "crcgcb", "m4m5m6", "a1a2a3", "l2", "mintensity", "hsl",
    "crcb", "o1o2", "redcoord",
)
BASIC_KERNELS = ("purity", "saturation", "luminance", "high_intensity_mask", "purity_display")
ALL_KERNELS = BASIC_KERNELS + tuple(f"invariant:{n}" for n in INVARIANTS) + ("exponential_transform",)

F32 = np.float32
BT601 = np.array([0.299, 0.587, 0.114], F32)
BT601_UNIT = BT601 / F32(255.0)


# --------------------------------------------------------------------------
# numpy transcriptions (the way one would write them in plain numpy:
# float32 arithmetic on the 8-bit scale, vectorised, float32 output)
# --------------------------------------------------------------------------

def np_purity(img: np.ndarray) -> np.ndarray:
    # The uint8 form 1 - mn/max(mx, 1), written as (mx - mn)/max(mx, 1): the
    # same operations, but black pixels give 0 as the contract says (not 1).
    mx = img.max(axis=2)
    mn = img.min(axis=2)
    return ((mx - mn) / np.maximum(mx, 1)).astype(F32)


def np_saturation(img: np.ndarray) -> np.ndarray:
    s = img.sum(axis=2, dtype=F32)
    mn = img.min(axis=2).astype(F32)
    return np.where(s > 0, 1 - 3 * mn / np.maximum(s, 1), F32(0))


def np_luminance(img: np.ndarray) -> np.ndarray:
    # `img @ w` (ufunc matmul); np.dot(img, w) on a 3-D array is ~9x slower
    # (one tiny dot call per pixel), so the fast idiom is the fair peer.
    return img @ BT601_UNIT


def np_high_intensity_mask(img: np.ndarray) -> np.ndarray:
    return img.sum(axis=2) > 3 * 0.9 * 255


def np_purity_display(img: np.ndarray) -> np.ndarray:
    # float64 (numpy's default for img / 255.0): float32 rounds ~0.1 % of the
    # uint8 outputs the other way; float64 matches chromaseg exactly.
    u = img / 255.0
    s = u.sum(axis=2)
    mn = u.min(axis=2)
    mx = u.max(axis=2)
    i = s / 3
    changed = (s > 0) & (mx != mn)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = (1 - mn / mx) / (1 - mn / i)
    k = np.where(changed, k, 1.0)[..., None]
    i = i[..., None]
    out = np.clip(i + k * (u - i), 0, 1)
    out = np.floor(out * 255 + 0.5).astype(np.uint8)
    return np.where(changed[..., None], out, img)


def _f(img: np.ndarray) -> np.ndarray:
    return img.astype(F32)


def _safe_div(num: np.ndarray, den: np.ndarray, fallback: float) -> np.ndarray:
    out = np.full(np.broadcast_shapes(num.shape, den.shape), fallback, dtype=np.result_type(num, den))
    return np.divide(num, den, out=out, where=den != 0)


def _mean_std(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # Accumulate in float64: a float32 reduction over the strided (0, 1) axes
    # is not pairwise and drifts by ~1e-3 relative at 1920x1080.
    return f.mean(axis=(0, 1), dtype=np.float64).astype(F32), f.std(axis=(0, 1), dtype=np.float64).astype(F32)


def _zscore(f: np.ndarray) -> np.ndarray:
    mean, std = _mean_std(f)
    return _safe_div(f - mean, std, 0.0)


def _greyworld(f: np.ndarray) -> np.ndarray:
    return _safe_div(f, f.mean(axis=(0, 1), dtype=np.float64).astype(F32), 0.0)


def _c1c2c3(f: np.ndarray) -> np.ndarray:
    r, g, b = f[..., 0], f[..., 1], f[..., 2]
    return np.stack(
        [np.arctan2(r, np.maximum(g, b)), np.arctan2(g, np.maximum(r, b)), np.arctan2(b, np.maximum(r, g))],
        axis=-1,
    )


def _edge_pad(p: np.ndarray) -> np.ndarray:
    return np.pad(p, ((1, 1), (1, 1), (0, 0)), mode="edge")


def _log_ratio_planes(img: np.ndarray) -> np.ndarray:
    lg = np.log(_f(img) + 1)
    r, g, b = lg[..., 0], lg[..., 1], lg[..., 2]
    return np.stack([r - g, r - b, g - b], axis=-1)


def inv_affine(img: np.ndarray) -> np.ndarray:
    return _zscore(_f(img))


def inv_greyworld(img: np.ndarray) -> np.ndarray:
    return _greyworld(_f(img))


def inv_rgb_rank(img: np.ndarray) -> np.ndarray:
    n = img.shape[0] * img.shape[1]
    out = np.empty(img.shape, F32)
    for c in range(3):
        ch = img[..., c]
        cdf = (np.cumsum(np.bincount(ch.ravel(), minlength=256)) / n).astype(F32)
        out[..., c] = cdf[ch]
    return out


def inv_ccci(img: np.ndarray) -> np.ndarray:
    lg = np.log(_f(img) + 1)
    p = _edge_pad(lg)
    return p[:-2, 1:-1] + p[2:, 1:-1] + p[1:-1, :-2] + p[1:-1, 2:] - 4 * lg


def inv_maxrgb(img: np.ndarray) -> np.ndarray:
    f = _f(img)
    return _safe_div(f, f.max(axis=(0, 1)), 0.0)


def inv_chromaticity(img: np.ndarray) -> np.ndarray:
    f = _f(img)
    return _safe_div(f, f.sum(axis=2, keepdims=True), 1 / 3)


def inv_comprehensive(img: np.ndarray, tolerance: float = 1e-7, max_iter: int = 50) -> np.ndarray:
    # float64: a 1e-7 tolerance on values ~1/3 is below float32 resolution.
    x = img.astype(np.float64)
    n = img.shape[0] * img.shape[1]
    for _ in range(max_iter):
        nx = _safe_div(x, x.sum(axis=2, keepdims=True), 1 / 3)
        nx *= _safe_div(np.full(3, n / 3), nx.sum(axis=(0, 1)), 0.0)
        change = np.abs(nx - x).max()
        x = nx
        if change < tolerance:
            break
    return x.astype(F32)


def inv_c1c2c3(img: np.ndarray) -> np.ndarray:
    return _c1c2c3(_f(img))


def inv_m1m2m3(img: np.ndarray) -> np.ndarray:
    p = _edge_pad(_log_ratio_planes(img))
    dx = (p[1:-1, 2:] - p[1:-1, :-2]) / 2
    dy = (p[2:, 1:-1] - p[:-2, 1:-1]) / 2
    return np.sqrt(dx * dx + dy * dy)


def inv_m4m5m6(img: np.ndarray) -> np.ndarray:
    p = _edge_pad(_log_ratio_planes(img))
    return (p[1:-1, 2:] - p[1:-1, :-2]) / 2


def _pairwise(f: np.ndarray, op: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    r, g, b = f[..., 0], f[..., 1], f[..., 2]
    d = np.stack([op(r - g), op(r - b), op(g - b)], axis=-1)
    return _safe_div(d, d.sum(axis=2, keepdims=True), 1 / 3)


def inv_l1l2l3(img: np.ndarray) -> np.ndarray:
    return _pairwise(_f(img), np.square)


def inv_l4l5l6(img: np.ndarray) -> np.ndarray:
    return _pairwise(_f(img), np.abs)


def inv_c4c5c6(img: np.ndarray) -> np.ndarray:
    return _c1c2c3(_greyworld(_f(img)))


def inv_crcgcb(img: np.ndarray) -> np.ndarray:
    f = _f(img)
    return f - (f @ BT601)[..., None]


def inv_a1a2a3(img: np.ndarray) -> np.ndarray:
    z = _zscore(_f(img)) + F32(0)  # + 0: no negative zero, as the sheet's atan2
    r, g, b = z[..., 0], z[..., 1], z[..., 2]
    return np.stack([np.arctan2(g, r), np.arctan2(b, g), np.arctan2(r, b)], axis=-1)


def inv_l2(img: np.ndarray) -> np.ndarray:
    f = _f(img)
    return _safe_div(f, np.sqrt((f * f).sum(axis=2, keepdims=True)), 1 / math.sqrt(3))


def inv_mintensity(img: np.ndarray) -> np.ndarray:
    f = _f(img)
    return _safe_div(f, f.max(axis=2, keepdims=True), 0.0)


def inv_hsl(img: np.ndarray) -> np.ndarray:
    # colorsys.rgb_to_hls, vectorised, channels ordered (H, S, L)
    u = img.astype(F32) * F32(1 / 255)
    r, g, b = u[..., 0], u[..., 1], u[..., 2]
    mx = u.max(axis=2)
    mn = u.min(axis=2)
    sm = mx + mn
    d = mx - mn
    l = sm / 2
    grey = d == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(l <= 0.5, d / sm, d / (2 - sm))
        rc, gc, bc = (mx - r) / d, (mx - g) / d, (mx - b) / d
    h = np.where(r == mx, bc - gc, np.where(g == mx, 2 + rc - bc, 4 + gc - rc))
    h = (h / 6) % 1
    h[grey] = 0
    s[grey] = 0
    return np.stack([h, s, l], axis=-1)


def inv_crcb(img: np.ndarray) -> np.ndarray:
    f = _f(img)
    r, g, b = f[..., 0], f[..., 1], f[..., 2]
    cr = 128 + F32(0.5) * r - F32(0.418688) * g - F32(0.081312) * b
    cb = 128 - F32(0.168736) * r - F32(0.331264) * g + F32(0.5) * b
    return np.stack([cr, cb], axis=-1)


def inv_o1o2(img: np.ndarray) -> np.ndarray:
    f = _f(img)
    r, g, b = f[..., 0], f[..., 1], f[..., 2]
    return np.stack([(r - g) * F32(1 / math.sqrt(2)), (r + g - 2 * b) * F32(1 / math.sqrt(6))], axis=-1)


def inv_redcoord(img: np.ndarray) -> np.ndarray:
    return _zscore(_f(img))


NP_INVARIANTS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    name: globals()[f"inv_{name}"] for name in INVARIANTS
}


def np_exponential_transform(x: np.ndarray, out_min: float = 0.0, out_max: float = 255.0) -> np.ndarray:
    mn = x.min(axis=(0, 1))
    mx = x.max(axis=(0, 1))
    span = mx - mn
    slope = _safe_div(np.full_like(span, math.log(out_max - out_min + 1)), span, 0.0)
    out = np.exp((np.clip(x, mn, mx) - mn) * slope) - 1 + F32(out_min)
    return np.clip(out, out_min, out_max, out=out)


# --------------------------------------------------------------------------
# OpenCV nearest equivalents
# --------------------------------------------------------------------------

def cv_hsv(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(img, cv2.COLOR_RGB2HSV)


def cv_gray(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)


def cv_high_intensity(img: np.ndarray) -> np.ndarray:
    return cv2.threshold(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY), 0.9 * 255, 255, cv2.THRESH_BINARY)[1]


def cv_hsv_round_trip(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(cv2.cvtColor(img, cv2.COLOR_RGB2HSV), cv2.COLOR_HSV2RGB)


def cv_hls(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(img, cv2.COLOR_RGB2HLS)


def cv_ycrcb(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(img, cv2.COLOR_RGB2YCrCb)


CV_PEERS: dict[str, tuple[Callable[[np.ndarray], np.ndarray], str]] = {
    "purity": (cv_hsv, "cvtColor RGB2HSV (S = 255(1 - min/max), uint8)"),
    "saturation": (cv_hsv, "cvtColor RGB2HSV (HSV S, not HSI S)"),
    "luminance": (cv_gray, "cvtColor RGB2GRAY (uint8)"),
    "high_intensity_mask": (cv_high_intensity, "cvtColor RGB2GRAY + threshold 0.9*255 (luma measure)"),
    "purity_display": (cv_hsv_round_trip, "cvtColor RGB2HSV + HSV2RGB round trip"),
    "invariant:hsl": (cv_hls, "cvtColor RGB2HLS (uint8, H in [0, 180))"),
    "invariant:crcb": (cv_ycrcb, "cvtColor RGB2YCrCb (uint8, 3 channels)"),
}


# --------------------------------------------------------------------------
# chromaseg calls
# --------------------------------------------------------------------------

def chromaseg_fn(kernel: str) -> Callable[[np.ndarray], np.ndarray] | None:
    if cc is None:
        return None
    if kernel.startswith("invariant:"):
        name = kernel.split(":", 1)[1]
        return lambda img: cc.invariant(img, name)
    return getattr(cc, kernel)


def numpy_fn(kernel: str) -> Callable[[np.ndarray], np.ndarray]:
    if kernel.startswith("invariant:"):
        return NP_INVARIANTS[kernel.split(":", 1)[1]]
    return globals()[f"np_{kernel}"]


# --------------------------------------------------------------------------
# images
# --------------------------------------------------------------------------

def read_rgb(path: Path) -> np.ndarray:
    if chromaseg is not None and hasattr(chromaseg, "io") and hasattr(chromaseg.io, "imread"):
        img = chromaseg.io.imread(str(path))
    else:
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise SystemExit(f"cannot read {path}")
        img = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    if img.dtype == np.uint16:
        img = ((img.astype(np.uint32) + 128) // 257).astype(np.uint8)
    return np.ascontiguousarray(img)


def load_images(sizes: list[tuple[int, int]], data: Path, photo: str | None) -> tuple[dict, list[str]]:
    """One contiguous uint8 RGB image per (w, h), and a description of the sources."""
    notes: list[str] = []
    sources: list[np.ndarray]
    if photo is not None:
        src = read_rgb(Path(photo))
        sources = [src]
        notes.append(f"photo {photo} {src.shape[1]}x{src.shape[0]}")
    elif (data / ENDOVIS).is_dir() and sorted((data / ENDOVIS).glob("*.png")):
        first = sorted((data / ENDOVIS).glob("*.png"))[0]
        src = read_rgb(first)
        sources = [src]
        notes.append(f"EndoVis'15 rigid frame {first.name} ({src.shape[1]}x{src.shape[0]}, ../shared/data/{ENDOVIS})")
    else:
        import skimage.data

        sources = [skimage.data.astronaut(), skimage.data.coffee()]
        notes.append("no ../shared/data: scikit-image astronaut (first size) and coffee (other sizes)")
    out = {}
    for k, (w, h) in enumerate(sizes):
        src = sources[min(k, len(sources) - 1)]
        if src.shape[:2] == (h, w):
            img = src.copy()
        else:
            img = cv2.resize(src, (w, h), interpolation=cv2.INTER_LINEAR)
        out[(w, h)] = np.ascontiguousarray(img)
    notes.append("other sizes: cv2.resize INTER_LINEAR")
    return out, notes


# --------------------------------------------------------------------------
# timing
# --------------------------------------------------------------------------

def measure(fns: dict[str, Callable[[], Any]], repeats: int, warmup: int, min_round_s: float) -> dict[str, float]:
    """Median per-call seconds of each function, timed in interleaved rounds."""
    number: dict[str, int] = {}
    for name, fn in fns.items():
        best = math.inf
        for _ in range(max(1, warmup)):
            t0 = time.perf_counter()
            fn()
            best = min(best, time.perf_counter() - t0)
        number[name] = max(1, math.ceil(min_round_s / max(best, 1e-9)))
    times: dict[str, list[float]] = {name: [] for name in fns}
    names = list(fns)
    gc.collect()
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for r in range(repeats):
            k = r % len(names)
            for name in names[k:] + names[:k]:
                fn, n = fns[name], number[name]
                t0 = time.perf_counter()
                for _ in range(n):
                    fn()
                times[name].append((time.perf_counter() - t0) / n)
    finally:
        if gc_was_enabled:
            gc.enable()
    return {name: statistics.median(v) for name, v in times.items()}


def fmt_ms(seconds: float | None) -> str:
    if seconds is None:
        return "—"
    ms = seconds * 1e3
    if ms < 1:
        return f"{ms:.3f}"
    if ms < 100:
        return f"{ms:.2f}"
    return f"{ms:.1f}"


def fmt_ratio(a: float | None, b: float | None) -> str:
    if a is None or b is None or b <= 0:
        return "—"
    return f"{a / b:.2f}"


# --------------------------------------------------------------------------
# machine description
# --------------------------------------------------------------------------

def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_lines(args: argparse.Namespace) -> list[str]:
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count() or 0
    cs_threads = chromaseg.get_num_threads() if chromaseg is not None else "—"
    cs_version = getattr(chromaseg, "__version__", "not importable") if chromaseg is not None else "not importable"
    env = {k: os.environ[k] for k in ("RAYON_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS") if k in os.environ}
    return [
        f"- CPU: {cpu_model()}; {os.cpu_count()} logical cores ({usable} usable by this process)",
        f"- threads: chromaseg {cs_threads}, OpenCV {cv2.getNumThreads()}, numpy 1",
        f"- chromaseg {cs_version}, numpy {np.__version__}, OpenCV {cv2.__version__}, "
        f"Python {platform.python_version()} ({platform.system()} {platform.release()})",
        f"- environment: {env if env else 'no RAYON_/OMP_/OPENBLAS_ thread variables set'}",
        f"- command: `{' '.join(shlex.quote(a) for a in [Path(sys.executable).name, *sys.argv])}`",
        f"- median of {args.repeats} interleaved rounds after {args.warmup} warm-up calls; "
        f"each round >= {args.min_round_ms:g} ms of calls; times are ms per call, outputs allocated",
        f"- date: {time.strftime('%Y-%m-%d %H:%M %Z')}",
    ]


# --------------------------------------------------------------------------
# main
# --------------------------------------------------------------------------

def parse_sizes(text: str) -> list[tuple[int, int]]:
    sizes = []
    for part in text.split(","):
        w, _, h = part.strip().lower().partition("x")
        if not (w.isdigit() and h.isdigit()) or int(w) < 1 or int(h) < 1:
            raise argparse.ArgumentTypeError(f"bad size {part!r}; expected WxH, e.g. 640x480")
        sizes.append((int(w), int(h)))
    return sizes


def parse_kernels(text: str) -> list[str]:
    chosen: list[str] = []
    for part in (p.strip() for p in text.split(",") if p.strip()):
        if part in ("all",):
            names = list(ALL_KERNELS)
        elif part in ("invariants", "invariant"):
            names = [k for k in ALL_KERNELS if k.startswith("invariant:")]
        elif part in ALL_KERNELS:
            names = [part]
        elif f"invariant:{part}" in ALL_KERNELS:
            names = [f"invariant:{part}"]
        else:
            raise argparse.ArgumentTypeError(
                f"unknown kernel {part!r}; choose from all, invariants, {', '.join(BASIC_KERNELS)}, "
                f"exponential_transform or an invariant name ({', '.join(INVARIANTS)})"
            )
        chosen += [n for n in names if n not in chosen]
    return [k for k in ALL_KERNELS if k in chosen]  # canonical order


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=parse_sizes, default=parse_sizes("640x480,1920x1080"),
                    help="comma-separated WxH list (default 640x480,1920x1080)")
    ap.add_argument("--repeats", type=int, default=30, help="timed rounds per kernel and size; median reported (default 30)")
    ap.add_argument("--warmup", type=int, default=3, help="untimed calls per implementation first (default 3)")
    ap.add_argument("--min-round-ms", type=float, default=2.0,
                    help="make each round's calls last at least this long (default 2 ms)")
    ap.add_argument("--kernels", type=parse_kernels, default=list(ALL_KERNELS),
                    help="comma-separated subset: all, invariants, purity, hsl, invariant:hsl, ...")
    ap.add_argument("--threads", type=int, default=None,
                    help="thread count for chromaseg AND OpenCV (default: their defaults)")
    ap.add_argument("--markdown", type=Path, default=None, help="also write the header and table to this file")
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA, help=f"shared data folder (default {DEFAULT_DATA})")
    ap.add_argument("--photo", default=None, help="use this image file instead (resized to every size)")
    ap.add_argument("--check", action="store_true",
                    help="also print max |numpy - chromaseg| per kernel (peer transcriptions' agreement)")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")

    if chromaseg is None:
        print(f"WARNING: chromaseg is not importable ({CHROMASEG_ERROR}); timing the peers only.", file=sys.stderr)
    if args.threads is not None:
        if args.threads < 1:
            ap.error("--threads must be >= 1")
        if chromaseg is not None:
            chromaseg.set_num_threads(args.threads)
        cv2.setNumThreads(args.threads)

    images, notes = load_images(args.sizes, args.data, args.photo)
    header = ["## chromaseg colour kernels vs numpy and OpenCV", "", *machine_lines(args),
              f"- images: {'; '.join(notes)}", ""]
    print("\n".join(header), flush=True)

    rows: list[list[str]] = []
    checks: list[str] = []
    cols = ["kernel", "size", "chromaseg ms", "numpy ms", "OpenCV ms", "copy ms",
            "numpy/chromaseg", "OpenCV/chromaseg", "chromaseg/copy"]
    for kernel in args.kernels:
        for (w, h) in args.sizes:
            img = images[(w, h)]
            # exponential_transform takes a real-valued image: the photo as float32 in [0, 1]
            x = img.astype(F32) / F32(255) if kernel == "exponential_transform" else img
            fns: dict[str, Callable[[], Any]] = {"copy": x.copy}
            cs = chromaseg_fn(kernel)
            if cs is not None:
                fns["chromaseg"] = functools.partial(cs, x)
            npf = numpy_fn(kernel)
            fns["numpy"] = functools.partial(npf, x)
            if kernel in CV_PEERS:
                cvf = CV_PEERS[kernel][0]
                fns["opencv"] = functools.partial(cvf, x)
            if args.check and cs is not None:
                a = np.asarray(cs(x), dtype=np.float64)
                b = np.asarray(npf(x), dtype=np.float64)
                diff = float(np.abs(a - b).max()) if a.shape == b.shape else math.nan
                checks.append(f"- {kernel} {w}x{h}: max |numpy - chromaseg| = {diff:.3g}"
                              + ("" if a.shape == b.shape else f" (shape {b.shape} vs {a.shape})"))
            t = measure(fns, args.repeats, args.warmup, args.min_round_ms / 1e3)
            tc, tn, to, tcp = t.get("chromaseg"), t["numpy"], t.get("opencv"), t["copy"]
            row = [kernel, f"{w}x{h}", fmt_ms(tc), fmt_ms(tn), fmt_ms(to), fmt_ms(tcp),
                   fmt_ratio(tn, tc), fmt_ratio(to, tc), fmt_ratio(tc, tcp)]
            rows.append(row)
            print("  " + "  ".join(row), file=sys.stderr, flush=True)

    table = ["| " + " | ".join(cols) + " |", "|" + "|".join(["---"] + ["---"] + ["---:"] * 7) + "|"]
    table += ["| " + " | ".join(r) + " |" for r in rows]
    used_cv = [k for k in args.kernels if k in CV_PEERS]
    footer = [""]
    if used_cv:
        footer.append("OpenCV peers (nearest equivalents, not identical results):")
        footer += [f"- {k}: {CV_PEERS[k][1]}" for k in used_cv]
    footer.append("- copy: `img.copy()` of the kernel's input (uint8 RGB; float32 for exponential_transform)")
    footer.append("- numpy: float32 transcriptions of the contract's formulas (purity_display and comprehensive in float64)")
    text = "\n".join(header + table + footer) + "\n"
    print("\n".join(table + footer))
    if checks:
        print("\nnumpy peer agreement:\n" + "\n".join(checks))
    if args.markdown is not None:
        args.markdown.write_text(text)
        print(f"\nwrote {args.markdown}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
