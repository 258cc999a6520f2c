"""Time saturation detection and two-exposure fusion against OpenCV.

Like the paper's Table 1, mask creation and blending are timed separately,
at 640×480, 1280×720 and 1920×1080, in one process on the same frames:

* ``chromaseg mask`` — :func:`chromaseg.exposure.saturation_mask` (activity,
  median, near-zero threshold, morphology), spatial and FFT activity;
* ``chromaseg fuse`` — :func:`chromaseg.exposure.fuse` end to end (DEFAULT
  with the spatial activity, DEFAULT with the FFT activity, PAPER), and its
  own per-stage timings (detect / align / blend);
* ``composed`` — the same DEFAULT method composed from the public kernels
  (the implementation before the native engine, kept as the path of uint16
  and float frames), for the engine's gain;
* the engine's own per-pass split (``FusionEngine.pass_times``), 1 against
  2 threads, the FFT activities of both frames in one batched call against
  two calls, and a 500-frame stream through
  :class:`~chromaseg.exposure.ExposureFuser` (per-frame time, RSS growth
  after warm-up);
* ``no restoration`` — a pair whose primary is well exposed:
  :class:`~chromaseg.exposure.ExposureFuser` (clipped-pixel pre-check) and
  :func:`~chromaseg.exposure.fuse` (full detection, then nothing to do);
* ``OpenCV MergeMertens`` — ``cv2.createMergeMertens().process`` on the
  pair, plus the conversion to uint8;
* ``OpenCV + numpy, same method`` — chromaseg's default method written with
  the obvious calls (``cv2.GaussianBlur`` minus the frame, ``cv2.medianBlur``,
  numpy thresholds, ``cv2.morphologyEx``, numpy weights and histogram
  mapping, ``cv2.pyrDown`` / ``cv2.pyrUp`` pyramids with the textbook
  two-pyramid blend): mask creation and blending rows.

The frames are a real bracket (``Office`` of the Waterloo MEF database,
darkest and brightest exposures) resized with ``cv2.INTER_AREA`` when
``../shared/data/exposure`` is present, else a synthetic bracket.

Usage::

    python benches/compare_exposure.py [--repeats 25] [--markdown docs/benchmarks.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

import chromaseg
from chromaseg import exposure
from chromaseg.exposure import _engine
from chromaseg.exposure.activity import fft_activities
from chromaseg.exposure.fusion import _fuse_composed

HERE = Path(__file__).resolve().parent
DATA = HERE.parent.parent / "shared" / "data" / "exposure" / "pmef-dataset4-mefdb" / "Office"


def frames(w: int, h: int) -> tuple[np.ndarray, np.ndarray, str]:
    files = sorted(DATA.glob("*")) if DATA.exists() else []
    if len(files) >= 2:
        d = cv2.imread(str(files[0]))[:, :, ::-1]
        b = cv2.imread(str(files[-1]))[:, :, ::-1]
        d = cv2.resize(d, (w, h), interpolation=cv2.INTER_AREA)
        b = cv2.resize(b, (w, h), interpolation=cv2.INTER_AREA)
        return np.ascontiguousarray(b), np.ascontiguousarray(d), "Office (Waterloo MEF), darkest + brightest"
    rng = np.random.default_rng(0)
    ramp = np.linspace(0.05, 1.0, w)[None, :, None]
    tex = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), 1.5)[:, :, None]
    s = ramp * (0.6 + 0.4 * tex) * np.ones(3)
    b = np.clip(s * 510, 0, 255).astype(np.uint8)
    d = np.clip(s * 128, 0, 255).astype(np.uint8)
    return b, d, "synthetic ramp bracket"


# ----- the same method, composed from OpenCV and numpy ---------------------


def cv_mask(prim: np.ndarray, p: exposure.FusionParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    f = cv2.cvtColor(prim, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
    s = float(np.sqrt(2 * p.n))
    a = (cv2.GaussianBlur(f, (0, 0), s, borderType=cv2.BORDER_REFLECT) - f) / (2 * np.pi)
    a = cv2.medianBlur(a, p.median_size)
    low = np.abs(a) <= p.threshold * np.abs(a).max()
    over = ((low & (f >= p.over_level)) | (f >= p.clip_high)).astype(np.uint8)
    under = ((low & (f <= p.under_level)) | (f <= p.clip_low)).astype(np.uint8)
    k1 = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * p.opening + 1,) * 2)
    k2 = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * p.dilation + 1,) * 2)
    over = cv2.dilate(cv2.morphologyEx(over, cv2.MORPH_OPEN, k1), k2)
    under = cv2.dilate(cv2.morphologyEx(under, cv2.MORPH_OPEN, k1), k2)
    return (over | under).astype(bool), f, a


def cv_blend(prim: np.ndarray, sec: np.ndarray, f: np.ndarray, a: np.ndarray, p: exposure.FusionParams) -> np.ndarray:
    fs = cv2.cvtColor(sec, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
    s = float(np.sqrt(2 * p.n))
    as_ = cv2.medianBlur((cv2.GaussianBlur(fs, (0, 0), s, borderType=cv2.BORDER_REFLECT) - fs) / (2 * np.pi), p.median_size)
    amax = max(np.abs(a).max(), np.abs(as_).max())
    k = -0.5 / p.exposedness_sigma**2
    wp = (np.abs(a) / amax + p.activity_floor) * np.exp(k * (f - 0.5) ** 2)
    ws = (np.abs(as_) / amax + p.activity_floor) * np.exp(k * (fs - 0.5) ** 2)
    m = ws / (wp + ws)
    cp = (f >= p.clip_high) | (f <= p.clip_low)
    cs = (fs >= p.clip_high) | (fs <= p.clip_low)
    m = np.where(cp & ~cs, 1.0, np.where(cs & ~cp, 0.0, m)).astype(np.float32)
    # histogram mapping per channel (numpy), roll-off, base-band alignment
    lut, _ = exposure.intensity_mapping(sec, prim, knee=p.knee, white=p.white)
    A = sec.astype(np.float32)
    diff = np.stack([lut[c][sec[:, :, c]] for c in range(3)], axis=-1) - A
    low = diff
    shapes = []
    for _ in range(p.alignment_level):
        shapes.append(low.shape[1::-1])
        low = cv2.pyrDown(low)
    for sh in reversed(shapes):
        low = cv2.pyrUp(low, dstsize=sh)
    A = A + low
    B = prim.astype(np.float32)
    ga, gb, gm = [A], [B], [m]
    for _ in range(p.levels - 1):
        ga.append(cv2.pyrDown(ga[-1]))
        gb.append(cv2.pyrDown(gb[-1]))
        gm.append(cv2.pyrDown(gm[-1]))
    out = gm[-1][:, :, None] * ga[-1] + (1 - gm[-1][:, :, None]) * gb[-1]
    for i in range(p.levels - 2, -1, -1):
        sz = ga[i].shape[1::-1]
        la = ga[i] - cv2.pyrUp(ga[i + 1], dstsize=sz)
        lb = gb[i] - cv2.pyrUp(gb[i + 1], dstsize=sz)
        out = gm[i][:, :, None] * la + (1 - gm[i][:, :, None]) * lb + cv2.pyrUp(out, dstsize=sz)
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)


def bench(cases: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    for fn in cases.values():
        fn()
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(repeats):  # interleaved rounds
        for k, fn in cases.items():
            t0 = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t0)
    return {k: float(np.median(v)) * 1e3 for k, v in times.items()}


def run(w: int, h: int, repeats: int) -> tuple[list[str], dict[str, float]]:
    prim, sec, name = frames(w, h)
    ok = np.ascontiguousarray(np.clip(prim.astype(np.float32) * 0.5 + 64, 0, 255).astype(np.uint8))
    ok_s = np.ascontiguousarray((ok // 3).astype(np.uint8))
    p = exposure.DEFAULT
    fuser = exposure.ExposureFuser()
    merge = cv2.createMergeMertens()
    pb, sb = prim[:, :, ::-1].copy(), sec[:, :, ::-1].copy()
    parts: dict[str, list[float]] = {"detect": [], "align": [], "blend": []}

    def fuse_default() -> None:
        r = exposure.fuse(prim, sec)
        for k in parts:
            parts[k].append(r.timings[k])

    def cv_full() -> None:
        m, f, a = cv_mask(prim, p)
        cv_blend(prim, sec, f, a, p)

    mask_cv = cv_mask(prim, p)
    cases: dict[str, Callable[[], object]] = {
        "chromaseg mask (spatial activity)": lambda: exposure.saturation_mask(prim),
        "chromaseg mask (FFT activity)": lambda: exposure.saturation_mask(prim, method="fft"),
        "chromaseg fuse, DEFAULT (spatial), end to end": fuse_default,
        "chromaseg fuse, DEFAULT, composed from the public kernels (before the engine)": lambda: _fuse_composed(
            prim, sec, p, None, time.perf_counter()
        ),
        "chromaseg fuse, DEFAULT with FFT activity": lambda: exposure.fuse(prim, sec, method="fft"),
        "chromaseg fuse, PAPER (FFT, mask, no alignment)": lambda: exposure.fuse(prim, sec, exposure.PAPER),
        "no restoration: ExposureFuser (pre-check)": lambda: fuser.process(ok, ok_s),
        "no restoration: fuse (full detection)": lambda: exposure.fuse(ok, ok_s),
        "OpenCV MergeMertens (+ to uint8)": lambda: np.clip(merge.process([pb, sb]) * 255 + 0.5, 0, 255).astype(np.uint8),
        "OpenCV + numpy: mask creation": lambda: cv_mask(prim, p),
        "OpenCV + numpy: blending": lambda: cv_blend(prim, sec, mask_cv[1], mask_cv[2], p),
        "OpenCV + numpy: whole method": cv_full,
    }
    assert not exposure.fuse(ok, ok_s).restored, "the no-restoration pair needs restoration"
    eng = _engine.cached_engine(prim.shape, p)
    passes: dict[str, list[float]] = {}

    def fuse_passes() -> None:
        fuse_default()
        for k, v in eng.pass_times():
            passes.setdefault(k, []).append(v)

    cases["chromaseg fuse, DEFAULT (spatial), end to end"] = fuse_passes
    res = bench(cases, repeats)
    for k, v in parts.items():
        res[f"  of which {k} (fuse's own timings)"] = float(np.median(v)) * 1e3
    order = list(cases)[:3] + [f"  of which {k} (fuse's own timings)" for k in parts] + list(cases)[3:]
    mert = res["OpenCV MergeMertens (+ to uint8)"]
    lines = [f"### {w}x{h}: {name}", "", "| what | median (ms) | MergeMertens / this |", "|---|---|---|"]
    for k in order:
        lines.append(f"| {k} | {res[k]:.2f} | {mert / res[k]:.2f}× |")
    # threads
    n0 = chromaseg.get_num_threads()

    def with_threads(n: int) -> Callable[[], object]:
        def go() -> object:
            chromaseg.set_num_threads(n)
            try:
                return exposure.fuse(prim, sec)
            finally:
                chromaseg.set_num_threads(n0)

        return go

    thr = bench({"1 thread": with_threads(1), f"{n0} threads": with_threads(n0)}, max(5, repeats // 2))
    # FFT activities: one batched call against two
    fft = bench(
        {
            "batched": lambda: fft_activities(prim, sec, p.n, p.boundary, batched=True),
            "two calls": lambda: (fft_activities(prim, None, p.n, p.boundary), fft_activities(sec, None, p.n, p.boundary)),
        },
        max(5, repeats // 2),
    )
    lines += ["", "Per pass of the native engine (`FusionEngine.pass_times`, medians over the rounds above):", ""]
    lines += ["| pass | median (ms) |", "|---|---|"]
    for k, v in passes.items():
        lines.append(f"| {k} | {1e3 * float(np.median(v)):.2f} |")
    lines.append(f"| sum of the passes | {sum(1e3 * float(np.median(v)) for v in passes.values()):.2f} |")
    lines += [
        "",
        f"`fuse` DEFAULT with 1 thread: {thr['1 thread']:.2f} ms, with {n0}: {thr[f'{n0} threads']:.2f} ms "
        f"({thr['1 thread'] / thr[f'{n0} threads']:.2f}×). FFT activities of both frames (numpy, float64): "
        f"{fft['batched']:.2f} ms in one batched call, {fft['two calls']:.2f} ms as two calls (the default).",
    ]
    if (w, h) == (640, 480):
        g = np.ascontiguousarray(prim[:, :, 1])
        act = bench(
            {f"{m} N={nn}": (lambda m=m, nn=nn: exposure.activity(g, float(nn), method=m))
             for nn in (5, 50, 500) for m in ("spatial", "fft")},
            max(5, repeats // 2),
        )
        lines += ["", "Activity of one 640×480 frame, spatial (Rust, kernel radius 4σ, σ = √(2N)) against FFT "
                  "(numpy, mirror border, cached transfer function):", "",
                  "| N | spatial (ms) | FFT (ms) |", "|---|---|---|"]
        for nn in (5, 50, 500):
            lines.append(f"| {nn} | {act[f'spatial N={nn}']:.2f} | {act[f'fft N={nn}']:.2f} |")
    res["threads 1"] = thr["1 thread"]
    res["threads n"] = thr[f"{n0} threads"]
    return lines, res


def rss_kib() -> int:
    """The resident set size of this process (KiB, Linux /proc)."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def stream(w: int, h: int, frames_n: int = 500) -> list[str]:
    """A stream of restorations through one ExposureFuser: per-frame time
    and RSS growth after a 20-frame warm-up (the results are dropped, as a
    SLAM front end that consumes each frame would)."""
    prim, sec, _ = frames(w, h)
    fuser = exposure.ExposureFuser(skip_below=0.0)
    for _ in range(20):
        fuser.process(prim, sec)
    r0 = rss_kib()
    ts = []
    peak = r0
    for k in range(frames_n):
        t0 = time.perf_counter()
        fuser.process(prim, sec)
        ts.append(time.perf_counter() - t0)
        if k % 50 == 0:
            peak = max(peak, rss_kib())
    r1 = rss_kib()
    return [
        f"Stream at {w}x{h}: {frames_n} restored frames through one `ExposureFuser` (its own workspace): "
        f"{1e3 * float(np.median(ts)):.2f} ms median per frame; RSS after warm-up {r0 / 1024:.1f} MiB, after the "
        f"stream {r1 / 1024:.1f} MiB (growth {(r1 - r0) / 1024:+.2f} MiB, peak {(peak - r0) / 1024:+.2f} MiB).",
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=25)
    ap.add_argument("--markdown", default=None, help="write the 'exposure' section of this file")
    args = ap.parse_args()
    body = [
        "<!-- generated by benches/compare_exposure.py; do not edit by hand -->",
        "## Saturation detection and exposure fusion (the paper's Table 1), against OpenCV",
        "",
        "`python benches/compare_exposure.py --markdown docs/benchmarks.md`: medians of "
        f"{args.repeats} interleaved rounds in one process, whole Python calls, chromaseg "
        f"{chromaseg.__version__} with {chromaseg.get_num_threads()} threads, OpenCV {cv2.__version__} "
        f"with {cv2.getNumThreads()} threads, Python {platform.python_version()}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. Rows are described in the script's docstring. "
        f"Load average (1 / 5 / 15 min) when written: {' / '.join(f'{x:.1f}' for x in os.getloadavg())} on {os.cpu_count()} cores.",
        "",
    ]
    summary = []
    for w, h in ((640, 480), (1280, 720), (1920, 1080)):
        lines, res = run(w, h, args.repeats)
        print("\n".join(lines), flush=True)
        body += lines + [""]
        mert = res["OpenCV MergeMertens (+ to uint8)"]
        fz = res["chromaseg fuse, DEFAULT (spatial), end to end"]
        comp = res["chromaseg fuse, DEFAULT, composed from the public kernels (before the engine)"]
        summary.append(
            f"- {w}×{h}: `fuse` {fz:.2f} ms, MergeMertens {mert:.2f} ms ({mert / fz:.2f}× faster); the composed "
            f"pipeline {comp:.2f} ms ({comp / fz:.2f}× the engine); no restoration (pre-check) "
            f"{res['no restoration: ExposureFuser (pre-check)']:.3f} ms."
        )
    s640 = stream(640, 480)
    print("\n".join(s640), flush=True)
    body[len(body):] = s640 + [""]
    body[5:5] = ["**Summary.**", ""] + summary + [""]
    if args.markdown:
        sys.path.insert(0, str(HERE))
        from docsection import write_section

        write_section(args.markdown, "exposure", "\n".join(body))


if __name__ == "__main__":
    main()
