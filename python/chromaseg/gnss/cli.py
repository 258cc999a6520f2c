"""``chromaseg gnss``: LOS / NLOS of every satellite in each fisheye frame.

``add_parser(subparsers)`` declares the command and ``run(args)`` runs it;
the per-frame work is :func:`process_frame`, so that a batch layer can call
it frame by frame (``run`` is a plain loop).
"""

from __future__ import annotations

import argparse
import csv
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ChromasegError, InvalidInputError
from .camera import RADIAL_MODELS, FisheyeCamera, RadialCamera, read_camera
from .satellites import Satellites
from .visibility import classify_satellites, format_skyline, match_times, sky_view_factor, skyline

__all__ = ["add_parser", "run", "process_frame", "load_camera", "frame_times"]

CSV_FIELDS = ["image", "time", "satellite", "azimuth", "elevation", "cn0", "verdict", "margin", "x", "y"]


def add_parser(subparsers: Any) -> None:
    """Declare ``chromaseg gnss`` on an argparse sub-parser collection."""
    p = subparsers.add_parser("gnss", help="LOS / NLOS of GNSS satellites from the sky mask of fisheye frames")
    p.add_argument("--images", nargs="+", required=True, help="upward fisheye frames (PNG / JPEG / TIFF)")
    p.add_argument("--model", required=True, help="sky model (.npz, from `chromaseg sky train`)")
    p.add_argument("--camera", default="equidistant:180",
                   help="camera file (.yaml OpenCV fisheye, .xml polynomial table, else OCamCalib "
                        "calib_results.txt) or MODEL[:FOV] of an ideal fisheye fitted to the lens circle "
                        f"({', '.join(RADIAL_MODELS)}; default equidistant:180)")
    p.add_argument("--heading", type=float, default=0.0, help="azimuth of the image top, degrees")
    p.add_argument("--pitch", type=float, default=0.0, help="optical axis tilt towards the heading, degrees")
    p.add_argument("--roll", type=float, default=0.0, help="optical axis tilt towards heading + 90, degrees")
    p.add_argument("--no-mirror", action="store_true",
                   help="the frames are sky-plot views (east right when north is up), not camera views")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--nmea", help="NMEA log (GSV sentences; UTC)")
    src.add_argument("--rinex-nav", help="RINEX 3 navigation file")
    p.add_argument("--position", help="LAT,LON,H of the receiver (degrees, metres) with --rinex-nav")
    p.add_argument("--rinex-obs", help="RINEX 3 observation file: C/N0, and its epochs as frame times by default")
    p.add_argument("--times", help="CSV of `image,time` (ISO 8601, the GNSS source's time scale)")
    p.add_argument("--time", help="one ISO 8601 time for every frame (a static receiver)")
    p.add_argument("--max-offset", type=float, default=0.5, help="largest frame-to-epoch offset, seconds")
    p.add_argument("--min-elevation", type=float, default=0.0, help="drop satellites below, degrees")
    p.add_argument("--output", default="chromaseg-gnss", help="output folder")
    p.add_argument("--no-overlays", action="store_true", help="do not write the overlay PNGs")
    p.set_defaults(func=run)


def load_camera(spec: str, roi: Any = None, *, heading: float = 0.0, pitch: float = 0.0, roll: float = 0.0,
                mirror: bool = True) -> FisheyeCamera:
    """A camera from a file, or ``MODEL[:FOV]`` fitted to a lens-circle ROI mask."""
    name, _, fov = spec.partition(":")
    if name in RADIAL_MODELS:
        if roi is None:
            raise InvalidInputError(f"camera: {spec!r} needs the lens circle (an ROI mask)")
        try:
            fv = float(fov) if fov else 180.0
        except ValueError:
            raise InvalidInputError(f"camera: expected MODEL[:FOV] with FOV in degrees, got {spec!r}") from None
        return RadialCamera.from_roi(roi, model=name, fov=fv, heading=heading, pitch=pitch, roll=roll,
                                     mirror=mirror)
    if not os.path.isfile(spec):
        raise InvalidInputError(f"camera: {spec!r} is neither a file nor one of {', '.join(RADIAL_MODELS)}")
    return read_camera(spec, heading=heading, pitch=pitch, roll=roll, mirror=mirror)


def process_frame(image: Any, *, classifier: Any, camera: FisheyeCamera, satellites: Satellites,
                  roi: Any = None) -> dict[str, Any]:
    """Classify the sky of one frame and the satellites of its epoch.

    Parameters
    ----------
    image : (H, W, 3) array_like
        The frame.
    classifier : chromaseg.sky.SkyClassifier
    camera : FisheyeCamera
        Of the frame's size.
    satellites : Satellites
        The satellites at the frame's epoch.
    roi : (H, W) array_like of bool, optional
        Lens ROI for the classifier (default: the camera's field of view).

    Returns
    -------
    dict
        ``sky_mask`` (H, W) bool, ``visibility`` (:class:`Visibility`),
        ``skyline`` (:class:`Skyline`), ``sky_view_factor`` (float).
    """
    r = camera.fov_mask() if roi is None else roi
    mask = classifier.predict(image, r)
    return {"sky_mask": mask, "visibility": classify_satellites(mask, camera, satellites),
            "skyline": skyline(mask, camera), "sky_view_factor": sky_view_factor(mask, camera)}


def frame_times(images: list[str], *, times_csv: str | None, time: str | None) -> np.ndarray:
    """Frame times from a CSV ``image,time`` (matched by file name) or one time for all."""
    if time is not None:
        try:
            return np.full(len(images), np.datetime64(time, "ns"))
        except ValueError:
            raise InvalidInputError(f"--time: expected an ISO 8601 time, got {time!r}") from None
    if times_csv is None:
        raise InvalidInputError("--times or --time is needed to date the frames (or --rinex-obs for a static "
                                "receiver with one frame)")
    table: dict[str, str] = {}
    with open(times_csv, newline="") as f:
        for row in csv.reader(f):
            if len(row) >= 2 and row[0] != "image":
                table[Path(row[0]).name] = row[1]
    out = []
    for im in images:
        t = table.get(Path(im).name)
        if t is None:
            raise InvalidInputError(f"--times: no time for {Path(im).name!r}")
        try:
            out.append(np.datetime64(t, "ns"))
        except ValueError:
            raise InvalidInputError(f"--times: bad time {t!r} for {Path(im).name!r}") from None
    return np.array(out, "datetime64[ns]")


def _position(spec: str | None) -> tuple[float, float, float]:
    if spec is None:
        raise InvalidInputError("--position LAT,LON,H is needed with --rinex-nav")
    try:
        lat, lon, h = (float(v) for v in spec.split(","))
    except ValueError:
        raise InvalidInputError(f"--position: expected LAT,LON,H, got {spec!r}") from None
    return lat, lon, h


def run(args: argparse.Namespace) -> int:
    """Run ``chromaseg gnss`` (a plain loop over the frames)."""
    from .. import io, sky
    from .orbits import read_rinex_nav, satellites_from_nav
    from .plot import overlay, sky_plot
    from .rinex_obs import read_rinex_obs, with_cn0
    from .satellites import read_nmea

    prog = "chromaseg gnss"
    try:
        out = Path(args.output)
        out.mkdir(parents=True, exist_ok=True)
        clf = sky.SkyClassifier.load(args.model)
        first = io.imread(args.images[0])
        roi = sky.lens_roi(first)
        cam = load_camera(args.camera, roi, heading=args.heading, pitch=args.pitch, roll=args.roll,
                          mirror=not args.no_mirror)
        obs = read_rinex_obs(args.rinex_obs) if args.rinex_obs else None
        if args.times is None and args.time is None and obs is not None and len(args.images) == 1:
            ftimes = np.array([obs.time[0]])
        else:
            ftimes = frame_times(args.images, times_csv=args.times, time=args.time)
        if args.nmea:
            log = read_nmea(args.nmea)
            allsats = log.satellites.unique()
            epochs = allsats.epochs
            m = match_times(ftimes, epochs, max_offset=args.max_offset)
            per_frame = [allsats.at(epochs[i]) if i >= 0 else None for i in m.index.tolist()]
            print(f"{args.nmea}: {len(log.satellites)} GSV entries, skipped {log.skipped}")
        else:
            nav = read_rinex_nav(args.rinex_nav)
            pos = _position(args.position)
            per_frame = []
            for t in ftimes:
                s = satellites_from_nav(nav, pos, t, min_elevation=args.min_elevation)
                if obs is not None:
                    s = with_cn0(s, obs, max_offset=args.max_offset)
                per_frame.append(s)
        rows: list[dict[str, Any]] = []
        summary: list[dict[str, Any]] = []
        for name, t, sats in zip(args.images, ftimes, per_frame):
            img = io.imread(name)
            stem = Path(name).stem
            if sats is None:
                print(f"{Path(name).name}: no GNSS epoch within {args.max_offset} s of {t}")
                continue
            sats = sats.select(sats.elevation >= args.min_elevation)
            res = process_frame(img, classifier=clf, camera=cam, satellites=sats, roi=roi)
            v = res["visibility"]
            for k in range(len(sats)):
                rows.append({"image": Path(name).name, "time": str(sats.time[k]), "satellite": str(sats.ids[k]),
                             "azimuth": round(float(sats.azimuth[k]), 3),
                             "elevation": round(float(sats.elevation[k]), 3),
                             "cn0": float(sats.cn0[k]) if sats.cn0[k] > 0 else "",
                             "verdict": str(v.verdict[k]),
                             "margin": round(float(v.margin[k]), 2),
                             "x": round(float(v.x[k]), 2), "y": round(float(v.y[k]), 2)})
            (out / f"{stem}_skyline.txt").write_text(format_skyline(res["skyline"]) + "\n")
            if not args.no_overlays:
                io.imwrite(out / f"{stem}_gnss.png", overlay(img, v, sky_mask=res["sky_mask"]))
                io.imwrite(out / f"{stem}_skyplot.png", sky_plot(sats, v, skyline=res["skyline"]))
            n_los, n_nlos = int(v.los.sum()), int(v.nlos.sum())
            summary.append({"image": Path(name).name, "los": n_los, "nlos": n_nlos,
                            "sky_view_factor": round(res["sky_view_factor"], 4)})
            print(f"{Path(name).name}: {n_los} LOS, {n_nlos} NLOS, SVF {res['sky_view_factor']:.3f}")
        with open(out / "satellites.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
            w.writeheader()
            w.writerows(rows)
        with open(out / "frames.csv", "w", newline="") as f:
            w2 = csv.DictWriter(f, fieldnames=["image", "los", "nlos", "sky_view_factor"])
            w2.writeheader()
            w2.writerows(summary)
    except (ChromasegError, OSError) as e:
        print(f"{prog}: error: {e}")
        return 2
    return 0
