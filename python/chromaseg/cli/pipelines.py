"""``chromaseg instrument``, ``chromaseg fuse`` and ``chromaseg sky``: the
pipeline commands, on the batch layer (:mod:`chromaseg.batch`).

Each pipeline is a picklable per-frame *step* (its parameters or model are
its attributes), so the same object runs here or, with ``--scheduler``, on
the workers of a Dask cluster (:mod:`chromaseg.parallel`), where it is
shipped once per worker.
"""

from __future__ import annotations

import argparse
import inspect
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import batch
from ..batch import Frame, FrameOutput
from ..errors import InvalidInputError
from . import _common as c

# --------------------------------------------------------------------------- instrument


def _instrument_output(frame: Frame, img: np.ndarray, res: Any, dt: float) -> FrameOutput:
    from .. import instrument

    row = {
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
    msg = (f"{frame.key}: {'found' if res.found else 'none'} area={row['area']} "
           f"candidates={row['candidates']} lines={'yes' if res.lines else 'no'} "
           f"{row['ms']} ms{'' if res.reason is None else ' (' + res.reason + ')'}")
    images = {"mask": res.mask, "overlay": instrument.overlay(img, res)}
    return FrameOutput(images=images, row=row, message=msg)


class InstrumentStep:
    """Per-frame step of ``chromaseg instrument``: :func:`chromaseg.instrument.segment`.

    Parameters
    ----------
    params : InstrumentParams
    """

    def __init__(self, params: Any) -> None:
        self.params = params

    def __call__(self, frame: Frame) -> FrameOutput:
        from .. import instrument

        img = frame.image
        t0 = time.perf_counter()
        res = instrument.segment(img, self.params)
        return _instrument_output(frame, img, res, time.perf_counter() - t0)


class TrackStep:
    """Per-frame step of ``chromaseg instrument --track``: one
    :class:`~chromaseg.instrument.InstrumentTracker`, reset whenever the
    frame size changes or a new video starts (its region of interest
    belongs to the previous frames)."""

    def __init__(self, params: Any) -> None:
        from .. import instrument

        self.tracker = instrument.InstrumentTracker(params)
        self._shape: tuple[int, ...] | None = None
        self._source: str | None = None

    def __call__(self, frame: Frame) -> FrameOutput:
        img = frame.image
        source = frame.ref.source if batch.is_video(frame.ref.source) else None
        if img.shape != self._shape or source != self._source:
            self.tracker.reset()
            self._shape, self._source = img.shape, source
        t0 = time.perf_counter()
        res = self.tracker.update(img)
        return _instrument_output(frame, img, res, time.perf_counter() - t0)


def instrument_cmd(args: argparse.Namespace) -> int:
    """Segment grey instruments in each frame; write masks, overlays and rows."""
    from .. import instrument

    params = instrument.PAPER if args.paper else instrument.DEFAULT
    sets = c.overrides(args.set)
    try:
        params = params.replace(**sets)
        params.validate()
    except (TypeError, ValueError) as exc:
        raise c.UsageError(f"--set: {exc}") from exc
    paths = c.inputs(args.images, args.recursive, args.output)
    step = TrackStep(params) if args.track else InstrumentStep(params)
    stream = c.frames(paths, args, decode_here=not args.scheduler)
    return c.run("chromaseg instrument", args, stream, step, c.total(paths), parallel_ok=not args.track)


# --------------------------------------------------------------------------- fuse


class FuseStep:
    """Per-frame step of ``chromaseg fuse``: :meth:`ExposureFuser.process`
    on the frame's (primary, secondary) images."""

    def __init__(self, params: Any, skip_below: float, masks: bool) -> None:
        from .. import exposure

        self.fuser = exposure.ExposureFuser(params, skip_below=skip_below)
        self.masks = masks

    def __call__(self, frame: Frame) -> FrameOutput:
        prim, sec = frame.images
        t0 = time.perf_counter()
        res = self.fuser.process(prim, sec)
        dt = time.perf_counter() - t0
        images: dict[str, Any] = {"fused": res.image}
        if self.masks:
            images["saturation"] = res.saturation.mask
            if res.weights is not None:
                images["weights"] = c.to_u8(res.weights, 0.0, 1.0)
        row = {
            "restored": res.restored,
            "saturated": round(res.saturation.fraction, 5),
            "over": round(res.saturation.over_fraction, 5),
            "under": round(res.saturation.under_fraction, 5),
            "ratio": round(res.ratio, 4),
            "ms": round(1000 * dt, 2),
        }
        msg = (f"{frame.key}: {'restored' if res.restored else 'kept'} "
               f"saturated={100 * res.saturation.fraction:.2f}% ratio={row['ratio']} {row['ms']} ms")
        return FrameOutput(images=images, row=row, message=msg)


def fuse_cmd(args: argparse.Namespace) -> int:
    """Restore the saturated regions of primary frames from secondary ones."""
    from .. import exposure

    params = exposure.PAPER if args.paper else exposure.DEFAULT
    sets = c.overrides(args.set)
    if isinstance(sets.get("exposure_values"), list):
        sets["exposure_values"] = tuple(sets["exposure_values"])
    try:
        params = params.replace(**sets)
        params.validate()
    except (TypeError, ValueError) as exc:
        raise c.UsageError(f"--set: {exc}") from exc
    prim = c.inputs(args.primary, args.recursive, args.output)
    sec = c.inputs(args.secondary, args.recursive, args.output)
    refs_p, refs_s = batch.frame_refs(prim), batch.frame_refs(sec)
    if refs_p is not None and refs_s is not None and len(refs_p) != len(refs_s):
        # image files only (a video's count is known only by decoding it)
        raise c.UsageError(f"{len(refs_p)} primary frame(s) but {len(refs_s)} secondary")
    n_p = c.total(prim)
    step = FuseStep(params, args.skip_below, args.masks)
    skip = batch.resume_filter(args.output) if args.resume else None
    # A pair is done when its primary's key is in the log.
    stream = batch.zip_frames(batch.iter_frames(prim, skip=skip), batch.iter_frames(sec))
    return c.run("chromaseg fuse", args, stream, step, n_p)


# --------------------------------------------------------------------------- sky


def _roi_spec(spec: str | None, default: Any = None) -> Any:
    """``--roi``: None (not given: ``default``), "none", "auto", "model"
    (the model's remembered rule) or a mask PNG."""
    if spec is None:
        return default
    if spec == "none":
        return None
    if spec in ("auto", "model"):
        return spec
    return c.read_image(spec, mode="gray") > 127


def _roi_for(roi: Any, shape: tuple[int, ...], spec: str | None) -> Any:
    if isinstance(roi, np.ndarray) and roi.shape != shape[:2]:
        raise InvalidInputError(f"--roi {spec}: {roi.shape[1]}x{roi.shape[0]} does not match the image "
                                f"{shape[1]}x{shape[0]}")
    return roi


class SkyStep:
    """Per-frame step of ``chromaseg sky classify``: :meth:`SkyClassifier.predict`.

    Parameters
    ----------
    clf : SkyClassifier
    roi : None, "auto", "model" or (M, N) bool ndarray
    spec : str or None
        The ``--roi`` text, for messages.
    """

    def __init__(self, clf: Any, roi: Any, spec: str | None) -> None:
        self.clf, self.roi, self.spec = clf, roi, spec

    def __call__(self, frame: Frame) -> FrameOutput:
        img = frame.image
        t0 = time.perf_counter()
        mask = self.clf.predict(img, _roi_for(self.roi, img.shape, self.spec))
        dt = time.perf_counter() - t0
        row = {"sky_fraction": round(float(mask.mean()), 5), "ms": round(1000 * dt, 2)}
        return FrameOutput(images={"sky": mask}, row=row,
                           message=f"{frame.key}: sky {100 * mask.mean():.1f}% {row['ms']} ms")


def _pairs(args: argparse.Namespace) -> tuple[list[np.ndarray], list[np.ndarray], list[Any]]:
    images = c.inputs(args.images, False)
    masks = c.inputs(args.masks, False)
    if len(images) != len(masks):
        raise InvalidInputError(f"{len(images)} image(s) but {len(masks)} mask(s)")
    imgs = [c.read_image(p) for p in images]
    ms = [c.read_image(p, mode="gray") > 127 for p in masks]
    for p, im, m in zip(images, imgs, ms):
        if im.shape[:2] != m.shape:
            raise InvalidInputError(f"{p}: {im.shape[1]}x{im.shape[0]} but its mask is {m.shape[1]}x{m.shape[0]}")
    # train: what is given is what the model remembers; evaluate: the model's rule by default
    roi = _roi_spec(args.roi, "model" if args.action == "evaluate" else None)
    return imgs, ms, [_roi_for(roi, im.shape, args.roi) for im in imgs]


def _sky_settings() -> list[str]:
    from .. import sky

    sig = inspect.signature(sky.SkyClassifier.__init__)
    return [n for n in sig.parameters if n not in ("self", "descriptor")]


def _save_model(clf: Any, path: str) -> None:
    p = Path(path)
    if p.is_dir():
        raise InvalidInputError(f"--model {p}: is a folder, expected a file name")
    try:
        with batch.atomic_write(p) as tmp:
            clf.save(tmp)
    except OSError as e:
        raise InvalidInputError(batch._decode_error(str(p), e)) from e


def sky_cmd(args: argparse.Namespace) -> int:
    """Train, apply or score a sky / not-sky classifier."""
    import json

    from .. import metrics, sky

    if args.action == "train":
        sets = c.overrides(args.set, _sky_settings())
        if args.append:
            clf = sky.SkyClassifier.load(args.model)
            if sets:
                raise c.UsageError("--set cannot change a model that --append extends")
        else:
            try:
                clf = sky.SkyClassifier(args.descriptor, **sets)
            except TypeError as exc:  # a JSON value of the wrong kind
                raise c.UsageError(f"--set: {exc}") from exc
        imgs, masks, rois = _pairs(args)
        t0 = time.perf_counter()
        if args.choose_k:
            folds = min(5, len(imgs))
            if folds < 2:
                raise c.UsageError("--choose-k needs at least 2 images")
            k = clf.choose_k(imgs, masks, rois, folds=folds)
            print(f"K = {k} by {folds}-fold block cross-validation")
        clf.fit(imgs, masks, rois, append=args.append)
        _save_model(clf, args.model)
        db = clf.database
        print(f"{args.model}: {len(db)} learning regions ({db.n_sky} sky, {db.n_other} other), "
              f"descriptor {clf.descriptor}, {1000 * (time.perf_counter() - t0):.0f} ms")
        return 0
    try:
        clf = sky.SkyClassifier.load(args.model)
    except OSError as e:
        raise InvalidInputError(batch._decode_error(args.model, e)) from e
    if args.action == "classify":
        paths = c.inputs(args.images, args.recursive, args.output)
        step = SkyStep(clf, _roi_spec(args.roi, "model"), args.roi)
        stream = c.frames(paths, args, decode_here=not args.scheduler)
        return c.run("chromaseg sky classify", args, stream, step, c.total(paths))
    imgs, masks, rois = _pairs(args)
    preds, rs = [], []
    for img, r in zip(imgs, rois):
        pr = clf._prepare(img, r)[1]
        rs.append(pr)
        preds.append(clf.predict(img, pr))
    sc = metrics.segmentation_scores(preds, masks, rs)
    res = {"mean": sc.as_dict(), "pooled": sc.pooled, "images": len(imgs)}
    print(json.dumps(res, indent=1))
    if args.output:
        c.write_json(args.output, res)
    return 0


def add_parsers(sub: Any) -> None:
    """Add ``instrument``, ``fuse`` and ``sky`` to the subcommands."""
    ins = sub.add_parser("instrument", help="segment grey surgical instruments; write masks, overlays and JSON Lines")
    ins.add_argument("images", nargs="+",
                     help="frames: image files, globs, folders or videos (in video order with --track)")
    ins.add_argument("--paper", action="store_true", help="the paper's configuration instead of chromaseg's")
    ins.add_argument("--track", action="store_true", help="frames are a video: reuse thresholds and region")
    ins.add_argument("--set", action="append", metavar="NAME=VALUE",
                     help="override a parameter of InstrumentParams (JSON value), repeatable")
    c.add_batch_options(ins, "chromaseg-instrument")
    ins.set_defaults(func=instrument_cmd)

    fu = sub.add_parser("fuse", help="restore saturated regions of primary frames from a second exposure")
    fu.add_argument("--primary", nargs="+", required=True, help="primary-camera frames (files, globs, folders, videos)")
    fu.add_argument("--secondary", nargs="+", required=True, help="second-camera frames, same count and order")
    fu.add_argument("--paper", action="store_true", help="the paper's configuration instead of chromaseg's")
    fu.add_argument("--masks", action="store_true", help="also write the saturation mask and weights")
    fu.add_argument("--skip-below", type=c.fraction_arg, default=0.001,
                    help="skip frames with fewer clipped pixels than this fraction, in [0, 1] (0: never skip)")
    fu.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="override a parameter of FusionParams (JSON value), repeatable")
    c.add_batch_options(fu, "chromaseg-fuse")
    fu.set_defaults(func=fuse_cmd)

    sk = sub.add_parser("sky", help="sky / not-sky classification: train, classify, evaluate")
    sks = sk.add_subparsers(dest="action", required=True)
    tr = sks.add_parser("train", help="learn a model from images and sky masks (255 = sky)")
    tr.add_argument("--images", nargs="+", required=True, help="RGB frames (files, globs or folders)")
    tr.add_argument("--masks", nargs="+", required=True, help="sky masks, same count and order")
    tr.add_argument("--model", required=True, help="model file to write (.npz)")
    tr.add_argument("--descriptor", default="rgb", help="region descriptor (see chromaseg.sky.DESCRIPTORS)")
    tr.add_argument("--choose-k", action="store_true", help="choose K by block cross-validation first")
    tr.add_argument("--append", action="store_true", help="add the images to an existing model")
    tr.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="a SkyClassifier argument (JSON value), repeatable")
    cl = sks.add_parser("classify", help="write the sky mask of each frame")
    cl.add_argument("images", nargs="+", help="frames: image files, globs, folders or videos")
    cl.add_argument("--model", required=True)
    c.add_batch_options(cl, "chromaseg-sky")
    ev = sks.add_parser("evaluate", help="score a model on labelled images (recall, precision, F1, accuracy, MCC)")
    ev.add_argument("--images", nargs="+", required=True)
    ev.add_argument("--masks", nargs="+", required=True)
    ev.add_argument("--model", required=True)
    ev.add_argument("--output", help="also write the scores to this JSON file")
    tr.add_argument("--roi", default=None,
                    help="valid pixels: 'auto' (detect the lens circle), a mask PNG, or none (default); "
                         "the model remembers it")
    for p_ in (cl, ev):
        p_.add_argument("--roi", default=None,
                        help="valid pixels: 'model' (default: the rule the model was trained with), "
                             "'auto', a mask PNG, or none")
    sk.set_defaults(func=sky_cmd)

