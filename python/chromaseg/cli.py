"""The ``chromaseg`` command.

``chromaseg demo`` runs the colour kernels on a real photo and writes PNG
results; ``chromaseg instrument`` segments surgical instruments in frames;
``chromaseg fuse`` restores saturated regions from a second exposure;
``chromaseg sky train | classify | evaluate`` learns, applies and scores a
sky / not-sky region classifier.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__, color, get_num_threads, io, set_num_threads


def _bundled_photo() -> Path:
    """A real photograph shipped inside scikit-image's wheel (coffee.png)."""
    try:
        import skimage.data
    except ImportError as e:
        raise SystemExit(
            "chromaseg demo: no --image given and scikit-image is not installed; "
            "install the demo extra (pip install 'chromaseg[demo]') or pass --image PATH"
        ) from e
    return Path(os.path.dirname(skimage.data.__file__)) / "coffee.png"


def _to_u8(x: np.ndarray, lo: float | None = None, hi: float | None = None) -> np.ndarray:
    """Scale a real image linearly to uint8 for display."""
    lo = float(x.min()) if lo is None else lo
    hi = float(x.max()) if hi is None else hi
    scaled = (x.astype(np.float64) - lo) / (hi - lo) if hi > lo else np.zeros(x.shape)
    return np.floor(np.clip(scaled, 0, 1) * 255 + 0.5).astype(np.uint8)


def demo(args: argparse.Namespace) -> int:
    path = Path(args.image) if args.image else _bundled_photo()
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    img = io.imread(path)
    timings: list[tuple[str, float]] = [("imread", time.perf_counter() - t0)]

    def timed(name: str, f, *a, **k):  # type: ignore[no-untyped-def]
        t = time.perf_counter()
        r = f(*a, **k)
        timings.append((name, time.perf_counter() - t))
        return r

    pur = timed("purity", color.purity, img)
    sat = timed("saturation", color.saturation, img)
    lum = timed("luminance", color.luminance, img)
    high = timed("high_intensity_mask", color.high_intensity_mask, img)
    disp = timed("purity_display", color.purity_display, img)
    affine = timed("invariant affine", color.invariant, img, "affine")
    simplified = timed("exponential_transform", color.exponential_transform, affine)
    c1 = timed("invariant c1c2c3", color.invariant, img, "c1c2c3")

    results = {
        "input.png": img,
        "purity.png": _to_u8(pur, 0, 1),
        "saturation.png": _to_u8(sat, 0, 1),
        "luminance.png": _to_u8(lum, 0, 1),
        "high_intensity.png": high,
        "purity_display.png": np.concatenate([img, disp], axis=1),
        "affine_et.png": _to_u8(simplified, 0, 255),
        "c1c2c3.png": _to_u8(c1, 0, np.pi / 2),
    }
    for name, arr in results.items():
        io.imwrite(out / name, arr)

    grey = pur < 0.2
    print(f"chromaseg {__version__} demo on {path.name} {img.shape[1]}x{img.shape[0]}, {get_num_threads()} threads")
    print(f"  purity: mean {pur.mean():.3f}; {100 * grey.mean():.1f} % of pixels nearly grey (S' < 0.2)")
    print(f"  saturation: mean {sat.mean():.3f} (purity is higher: {100 * (pur >= sat - 1e-6).mean():.0f} % of pixels)")
    print(f"  high-intensity pixels (> 90 % of full scale): {100 * high.mean():.2f} %")
    print("  timings (ms): " + ", ".join(f"{n} {1e3 * t:.2f}" for n, t in timings))
    print(f"  wrote {len(results)} PNG files to {out}/: " + ", ".join(results))
    return 0


def _overrides(items: list[str] | None, prog: str) -> dict[str, object] | None:
    import json

    out: dict[str, object] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not key or not sep:
            print(f"chromaseg {prog}: --set expects NAME=VALUE, got {item!r}", file=sys.stderr)
            return None
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def instrument_cmd(args: argparse.Namespace) -> int:
    """Segment grey instruments in each frame; write masks and overlays."""
    import json

    from . import instrument

    params = instrument.PAPER if args.paper else instrument.DEFAULT
    overrides = _overrides(args.set, "instrument")
    if overrides is None:
        return 2
    try:
        params = params.replace(**overrides)
        params.validate()
    except ValueError as exc:
        print(f"chromaseg instrument: {exc}", file=sys.stderr)
        return 2
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    tracker = instrument.InstrumentTracker(params) if args.track else None
    rows = []
    for name in args.images:
        path = Path(name)
        try:
            img = io.imread(path)
        except (OSError, ValueError) as exc:
            print(f"chromaseg instrument: {path}: {exc}", file=sys.stderr)
            return 1
        t0 = time.perf_counter()
        res = tracker.update(img) if tracker is not None else instrument.segment(img, params)
        dt = time.perf_counter() - t0
        io.imwrite(out / f"{path.stem}_mask.png", (res.mask * 255).astype(np.uint8))
        io.imwrite(out / f"{path.stem}_overlay.png", instrument.overlay(img, res))
        row = {
            "image": str(path),
            "found": res.found,
            "area": int(res.mask.sum()),
            "candidates": len(res.candidates),
            "thresholds": list(res.thresholds),
            "lines": None if res.lines is None else [
                {"rho": ln.rho, "theta": ln.theta, "p0": list(ln.p0), "p1": list(ln.p1), "inliers": ln.n_inliers}
                for ln in res.lines.lines],
            "confidence": None if res.lines is None else res.lines.confidence,
            "reason": res.reason,
            "ms": round(1000 * dt, 2),
        }
        rows.append(row)
        print(f"{path.name}: {'found' if res.found else 'none'} area={row['area']} "
              f"candidates={row['candidates']} lines={'yes' if res.lines else 'no'} "
              f"{row['ms']} ms{'' if res.reason is None else ' (' + res.reason + ')'}")
    (out / "results.json").write_text(json.dumps(rows, indent=1))
    return 0


def fuse_cmd(args: argparse.Namespace) -> int:
    """Restore the saturated regions of primary frames from secondary ones."""
    import json

    from . import exposure

    params = exposure.PAPER if args.paper else exposure.DEFAULT
    overrides = _overrides(args.set, "fuse")
    if overrides is None:
        return 2
    if isinstance(overrides.get("exposure_values"), list):
        overrides["exposure_values"] = tuple(overrides["exposure_values"])  # type: ignore[arg-type]
    try:
        params = params.replace(**overrides)
        params.validate()
    except ValueError as exc:
        print(f"chromaseg fuse: {exc}", file=sys.stderr)
        return 2
    if len(args.primary) != len(args.secondary):
        print(f"chromaseg fuse: {len(args.primary)} primary frame(s) but {len(args.secondary)} secondary",
              file=sys.stderr)
        return 2
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    fuser = exposure.ExposureFuser(params, skip_below=args.skip_below)
    rows = []
    for pname, sname in zip(args.primary, args.secondary):
        try:
            prim, sec = io.imread(pname), io.imread(sname)
        except (OSError, ValueError) as exc:
            print(f"chromaseg fuse: {exc}", file=sys.stderr)
            return 1
        t0 = time.perf_counter()
        try:
            res = fuser.process(prim, sec)
        except ValueError as exc:
            print(f"chromaseg fuse: {pname}: {exc}", file=sys.stderr)
            return 1
        dt = time.perf_counter() - t0
        stem = Path(pname).stem
        io.imwrite(out / f"{stem}_fused.png", res.image)
        if args.masks:
            io.imwrite(out / f"{stem}_saturation.png", (res.saturation.mask * 255).astype(np.uint8))
            if res.weights is not None:
                io.imwrite(out / f"{stem}_weights.png", _to_u8(res.weights, 0.0, 1.0))
        row = {
            "primary": str(pname),
            "secondary": str(sname),
            "restored": res.restored,
            "saturated": round(res.saturation.fraction, 5),
            "over": round(res.saturation.over_fraction, 5),
            "under": round(res.saturation.under_fraction, 5),
            "ratio": round(res.ratio, 4),
            "ms": round(1000 * dt, 2),
        }
        rows.append(row)
        print(f"{Path(pname).name}: {'restored' if res.restored else 'kept'} "
              f"saturated={100 * res.saturation.fraction:.2f}% ratio={row['ratio']} {row['ms']} ms")
    (out / "results.json").write_text(json.dumps(rows, indent=1))
    return 0


def _sky_roi(spec: str | None, shape: tuple[int, ...]) -> object:
    if spec is None or spec == "none":
        return None
    if spec == "auto":
        return "auto"
    roi = io.imread(spec, mode="gray") > 127
    if roi.shape != shape[:2]:
        raise ValueError(f"--roi {spec}: {roi.shape[1]}x{roi.shape[0]} does not match the image {shape[1]}x{shape[0]}")
    return roi


def _sky_pairs(args: argparse.Namespace) -> tuple[list[np.ndarray], list[np.ndarray], list[object]]:
    if len(args.images) != len(args.masks):
        raise ValueError(f"{len(args.images)} image(s) but {len(args.masks)} mask(s)")
    imgs = [io.imread(p) for p in args.images]
    masks = [io.imread(p, mode="gray") > 127 for p in args.masks]
    rois = [_sky_roi(args.roi, im.shape) for im in imgs]
    return imgs, masks, rois


def sky_cmd(args: argparse.Namespace) -> int:
    """Train, apply or score a sky / not-sky classifier."""
    import json

    from . import metrics, sky

    prog = f"chromaseg sky {args.action}"
    try:
        if args.action == "train":
            overrides = _overrides(args.set, "sky train")
            if overrides is None:
                return 2
            if args.append:
                clf = sky.SkyClassifier.load(args.model)
                if overrides:
                    raise ValueError("--set cannot change a model that --append extends")
            else:
                clf = sky.SkyClassifier(args.descriptor, **overrides)  # type: ignore[arg-type]
            imgs, masks, rois = _sky_pairs(args)
            t0 = time.perf_counter()
            if args.choose_k:
                k = clf.choose_k(imgs, masks, rois, folds=min(5, len(imgs)))
                print(f"K = {k} by {min(5, len(imgs))}-fold block cross-validation")
            clf.fit(imgs, masks, rois, append=args.append)
            clf.save(args.model)
            db = clf.database
            print(f"{args.model}: {len(db)} learning regions ({db.n_sky} sky, {db.n_other} other), "
                  f"descriptor {clf.descriptor}, {1000 * (time.perf_counter() - t0):.0f} ms")
            return 0
        clf = sky.SkyClassifier.load(args.model)
        if args.action == "classify":
            out = Path(args.output)
            out.mkdir(parents=True, exist_ok=True)
            rows = []
            for name in args.images:
                img = io.imread(name)
                t0 = time.perf_counter()
                mask = clf.predict(img, _sky_roi(args.roi, img.shape))
                dt = time.perf_counter() - t0
                io.imwrite(out / f"{Path(name).stem}_sky.png", (mask * 255).astype(np.uint8))
                rows.append({"image": str(name), "sky_fraction": round(float(mask.mean()), 5),
                             "ms": round(1000 * dt, 2)})
                print(f"{Path(name).name}: sky {100 * mask.mean():.1f}% {rows[-1]['ms']} ms")
            (out / "results.json").write_text(json.dumps(rows, indent=1))
            return 0
        imgs, masks, rois = _sky_pairs(args)
        preds, rs = [], []
        for img, r in zip(imgs, rois):
            pr = clf._prepare(img, r)[1]
            rs.append(pr)
            preds.append(clf.predict(img, pr))
        sc = metrics.segmentation_scores(preds, masks, rs)
        res = {"mean": sc.as_dict(), "pooled": sc.pooled, "images": len(imgs)}
        print(json.dumps(res, indent=1))
        if args.output:
            Path(args.output).write_text(json.dumps(res, indent=1))
        return 0
    except (OSError, ValueError) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="chromaseg", description=__doc__)
    parser.add_argument("--version", action="version", version=f"chromaseg {__version__}")
    parser.add_argument("--threads", type=int, default=None, help="worker threads (default: all cores)")
    sub = parser.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="run the colour kernels on a real photo and write PNG results")
    d.add_argument("--image", help="input image (default: coffee.png shipped with scikit-image)")
    d.add_argument("--output", default="chromaseg-demo", help="output folder (default: ./chromaseg-demo)")
    d.set_defaults(func=demo)
    ins = sub.add_parser("instrument", help="segment grey surgical instruments; write masks, overlays and JSON")
    ins.add_argument("images", nargs="+", help="frames (PNG / JPEG / TIFF), in video order with --track")
    ins.add_argument("--output", default="chromaseg-instrument", help="output folder")
    ins.add_argument("--paper", action="store_true", help="the paper's configuration instead of chromaseg's")
    ins.add_argument("--track", action="store_true", help="frames are a video: reuse thresholds and region")
    ins.add_argument("--set", action="append", metavar="NAME=VALUE",
                     help="override a parameter of InstrumentParams (JSON value), repeatable")
    ins.set_defaults(func=instrument_cmd)
    fu = sub.add_parser("fuse", help="restore saturated regions of primary frames from a second exposure")
    fu.add_argument("--primary", nargs="+", required=True, help="primary-camera frames, in order")
    fu.add_argument("--secondary", nargs="+", required=True, help="second-camera frames, same count and order")
    fu.add_argument("--output", default="chromaseg-fuse", help="output folder")
    fu.add_argument("--paper", action="store_true", help="the paper's configuration instead of chromaseg's")
    fu.add_argument("--masks", action="store_true", help="also write the saturation mask and weights")
    fu.add_argument("--skip-below", type=float, default=0.001,
                    help="skip frames with fewer clipped pixels than this fraction (0: never skip)")
    fu.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="override a parameter of FusionParams (JSON value), repeatable")
    fu.set_defaults(func=fuse_cmd)
    sk = sub.add_parser("sky", help="sky / not-sky classification: train, classify, evaluate")
    sks = sk.add_subparsers(dest="action", required=True)
    tr = sks.add_parser("train", help="learn a model from images and sky masks (255 = sky)")
    tr.add_argument("--images", nargs="+", required=True, help="RGB frames")
    tr.add_argument("--masks", nargs="+", required=True, help="sky masks, same count and order")
    tr.add_argument("--model", required=True, help="model file to write (.npz)")
    tr.add_argument("--descriptor", default="rgb", help="region descriptor (see chromaseg.sky.DESCRIPTORS)")
    tr.add_argument("--choose-k", action="store_true", help="choose K by block cross-validation first")
    tr.add_argument("--append", action="store_true", help="add the images to an existing model")
    tr.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="a SkyClassifier argument (JSON value), repeatable")
    cl = sks.add_parser("classify", help="write the sky mask of each image")
    cl.add_argument("images", nargs="+")
    cl.add_argument("--model", required=True)
    cl.add_argument("--output", default="chromaseg-sky", help="output folder")
    ev = sks.add_parser("evaluate", help="score a model on labelled images (recall, precision, F1, accuracy, MCC)")
    ev.add_argument("--images", nargs="+", required=True)
    ev.add_argument("--masks", nargs="+", required=True)
    ev.add_argument("--model", required=True)
    ev.add_argument("--output", help="also write the scores to this JSON file")
    for p_ in (tr, cl, ev):
        p_.add_argument("--roi", default=None,
                        help="valid pixels: 'auto' (detect the lens circle), a mask PNG, or none (default)")
    sk.set_defaults(func=sky_cmd)
    args = parser.parse_args(argv)
    if args.threads is not None:
        set_num_threads(args.threads)
    return int(args.func(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
