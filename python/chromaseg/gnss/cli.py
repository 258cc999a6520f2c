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
    """Declare ``chromaseg gnss`` on an argparse sub-parser collection (the
    batch options of every pipeline command included: ``--output``,
    ``--resume``, ``--keep-going``, ``--scheduler``, ...)."""
    from ..cli._common import add_batch_options

    p = subparsers.add_parser("gnss", help="LOS / NLOS of GNSS satellites from the sky mask of fisheye frames")
    p.add_argument("--images", nargs="+", required=True,
                   help="upward fisheye frames: files, globs, folders or videos")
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
    p.add_argument("--rinex-obs", help="RINEX 3 observation file: C/N0, and its first epoch as the time of a "
                                       "single frame by default")
    p.add_argument("--times", help="CSV of `image,time` (ISO 8601, the GNSS source's time scale)")
    p.add_argument("--time", help="ISO 8601 time of every image, or of a video's first frame (later frames add "
                                  "their timestamps)")
    p.add_argument("--max-offset", type=float, default=0.5, help="largest frame-to-epoch offset, seconds")
    p.add_argument("--min-elevation", type=float, default=0.0, help="drop satellites below, degrees")
    p.add_argument("--no-overlays", action="store_true", help="do not write the overlay PNGs")
    add_batch_options(p, "chromaseg-gnss")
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


class GnssStep:
    """Per-frame step of ``chromaseg gnss`` for :func:`chromaseg.batch.run_batch`:
    the frame's time, its satellites, :func:`process_frame`, and one JSON row
    (time, LOS / NLOS counts, sky-view factor, the 360-value skyline and
    every satellite's verdict) plus the overlay and sky-plot images.

    The camera is fitted to the first frame's lens circle
    (:func:`chromaseg.sky.lens_roi`) unless ``camera`` is a file; frames
    whose time has no GNSS epoch within ``max_offset`` get a row that says
    so and no satellites.
    """

    def __init__(self, args: argparse.Namespace, classifier: Any) -> None:
        from .orbits import read_rinex_nav
        from .rinex_obs import read_rinex_obs
        from .satellites import read_nmea

        self.clf = classifier
        self.spec, self.orient = args.camera, dict(heading=args.heading, pitch=args.pitch, roll=args.roll,
                                                    mirror=not args.no_mirror)
        self.camera: FisheyeCamera | None = None
        self.roi: Any = None
        self.max_offset = float(args.max_offset)
        self.min_elevation = float(args.min_elevation)
        self.overlays = not args.no_overlays
        self.obs = read_rinex_obs(args.rinex_obs) if args.rinex_obs else None
        self.start: np.datetime64 | None = None
        self.table: dict[str, np.datetime64] = {}
        if args.time is not None:
            self.start = frame_times(["x"], times_csv=None, time=args.time)[0]
        elif args.times is not None:
            self.table = _times_table(args.times)
        elif self.obs is None:
            raise InvalidInputError("--times or --time is needed to date the frames (or --rinex-obs for a static "
                                    "receiver)")
        self.nav: Any = None
        self.pos: tuple[float, float, float] | None = None
        self.nmea: Satellites | None = None
        if args.nmea:
            log = read_nmea(args.nmea)
            self.nmea = log.satellites.unique()
            print(f"{args.nmea}: {len(log.satellites)} GSV entries, skipped {log.skipped}")
        else:
            self.nav = read_rinex_nav(args.rinex_nav)
            self.pos = _position(args.position)

    def time_of(self, ref: Any) -> np.datetime64:
        """The frame's GNSS time: ``--times`` by file name, ``--time`` plus the
        video timestamp, or the observation file's first epoch."""
        name = Path(ref.source).name
        if self.table:
            if name not in self.table:
                raise InvalidInputError(f"--times: no time for {name!r}")
            return self.table[name]
        if self.start is not None:
            return self.start + np.timedelta64(int(round((ref.time or 0.0) * 1e9)), "ns")
        if self.obs is not None and len(self.obs.time):
            return np.datetime64(self.obs.time[0], "ns")
        raise InvalidInputError("--times or --time is needed to date the frames (or --rinex-obs for a static "
                                "receiver)")

    def satellites(self, t: np.datetime64) -> Satellites | None:
        from .orbits import satellites_from_nav
        from .rinex_obs import with_cn0

        if self.nmea is not None:
            epochs = self.nmea.epochs
            m = match_times(np.array([t]), epochs, max_offset=self.max_offset)
            i = int(m.index[0])
            sats = None if i < 0 else self.nmea.at(epochs[i])
        else:
            sats = satellites_from_nav(self.nav, self.pos, t, min_elevation=self.min_elevation)
            if self.obs is not None:
                sats = with_cn0(sats, self.obs, max_offset=self.max_offset)
        return None if sats is None else sats.select(sats.elevation >= self.min_elevation)

    def __call__(self, frame: Any) -> Any:
        from .. import sky
        from ..batch import FrameOutput
        from .plot import overlay, sky_plot

        img = frame.image
        if self.camera is None:
            self.roi = sky.lens_roi(img)
            self.camera = load_camera(self.spec, self.roi, **self.orient)
        t = self.time_of(frame.ref)
        sats = self.satellites(t)
        if sats is None:
            return FrameOutput(row={"time": str(t), "note": f"no GNSS epoch within {self.max_offset} s"},
                               message=f"{frame.key}: no GNSS epoch within {self.max_offset} s of {t}")
        res = process_frame(img, classifier=self.clf, camera=self.camera, satellites=sats, roi=self.roi)
        v = res["visibility"]
        sat_rows = [{"satellite": str(sats.ids[k]), "time": str(sats.time[k]),
                     "azimuth": round(float(sats.azimuth[k]), 3), "elevation": round(float(sats.elevation[k]), 3),
                     "cn0": float(sats.cn0[k]) if sats.cn0[k] > 0 else None, "verdict": str(v.verdict[k]),
                     "margin": round(float(v.margin[k]), 2), "x": round(float(v.x[k]), 2),
                     "y": round(float(v.y[k]), 2)} for k in range(len(sats))]
        n_los, n_nlos = int(v.los.sum()), int(v.nlos.sum())
        row = {"time": str(t), "los": n_los, "nlos": n_nlos, "sky_view_factor": round(res["sky_view_factor"], 4),
               "skyline": format_skyline(res["skyline"]), "satellites": sat_rows}
        images = {"sky": res["sky_mask"]}
        if self.overlays:
            images["gnss"] = overlay(img, v, sky_mask=res["sky_mask"])
            images["skyplot"] = sky_plot(sats, v, skyline=res["skyline"])
        return FrameOutput(images=images, row=row,
                           message=f"{frame.key}: {n_los} LOS, {n_nlos} NLOS, SVF {res['sky_view_factor']:.3f}")


def _times_table(path: str) -> dict[str, np.datetime64]:
    table: dict[str, np.datetime64] = {}
    with open(path, newline="") as f:
        for row in csv.reader(f):
            if len(row) >= 2 and row[0] != "image":
                try:
                    table[Path(row[0]).name] = np.datetime64(row[1], "ns")
                except ValueError:
                    raise InvalidInputError(f"--times: bad time {row[1]!r} for {row[0]!r}") from None
    return table


def write_tables(output: str | os.PathLike[str]) -> int:
    """``satellites.csv`` (one row per frame and satellite), ``frames.csv``
    and ``KEY_skyline.txt`` files from the batch log, every frame of every
    (resumed) run included; written atomically. Returns the satellite rows."""
    from ..batch import atomic_write, write_text
    from ..cli._common import log_rows

    out = Path(output)
    sat_rows: list[dict[str, Any]] = []
    frame_rows: list[dict[str, Any]] = []
    for r in log_rows(out):
        if "satellites" not in r:
            continue
        name = str(r.get("key", ""))
        frame_rows.append({"image": name, "los": r["los"], "nlos": r["nlos"], "sky_view_factor": r["sky_view_factor"]})
        for s in r["satellites"]:
            sat_rows.append({"image": name, **{k: ("" if s.get(k) is None else s[k]) for k in CSV_FIELDS[1:]}})
        write_text(out / f"{name}_skyline.txt", r["skyline"] + "\n")
    for fname, fields, rows in (("satellites.csv", CSV_FIELDS, sat_rows),
                                ("frames.csv", ["image", "los", "nlos", "sky_view_factor"], frame_rows)):
        with atomic_write(out / fname) as tmp, open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=fields)
            w.writeheader()
            w.writerows(rows)
    return len(sat_rows)


def run(args: argparse.Namespace) -> int:
    """Run ``chromaseg gnss`` on the batch layer (folders, videos, progress,
    ``--resume``, ``--keep-going``, ``--scheduler``), then write the CSV tables."""
    from .. import sky
    from ..batch import _decode_error
    from ..cli import _common as c

    try:
        clf = sky.SkyClassifier.load(args.model)
    except OSError as e:
        raise InvalidInputError(_decode_error(args.model, e)) from e
    step = GnssStep(args, clf)
    paths = c.inputs(args.images, args.recursive, args.output)
    stream = c.frames(paths, args, decode_here=not args.scheduler)
    status = c.run("chromaseg gnss", args, stream, step, c.total(paths))
    if status == 0:
        n = write_tables(args.output)
        print(f"{n} satellite verdicts in {Path(args.output) / 'satellites.csv'}")
    return status
