"""Case generators of the fuzz suite: every public function with random and
degenerate arguments, mutated image and model files, CLI invocations.

Each case is built from ``(category, seed)`` alone, so any outcome can be
replayed with ``python tests/fuzz/driver.py --replay CATEGORY:SEED``.
"""

from __future__ import annotations

import inspect
import io as _pyio
import json
import os
import struct
import tempfile
import zlib
from typing import Any, Callable

import numpy as np

import chromaseg
from chromaseg import (
    batch,
    color,
    edges,
    exposure,
    filters,
    geometry,
    gnss,
    instrument,
    io,
    metrics,
    pyramid,
    regions,
    sky,
    texture,
    threshold,
)

MODULES = [color, filters, threshold, regions, edges, pyramid, geometry, texture, metrics, instrument, exposure, sky, io,
           gnss, batch]

#: Containers of results: building them with garbage says nothing.
SKIP = {
    "SRMResult", "RegionGraph", "Components", "LineFit", "RefinedLine", "Candidate", "Line", "LinePair",
    "InstrumentResult", "GreyMaps", "SaturationMask", "FusionResult", "DescriptorInfo", "RegionDescriptors",
    "RegionPrediction", "SegmentationScores", "Confusion", "RecursiveOtsu", "CylinderAxis", "InsertionPoint",
    "Undistorter", "AzEl", "Directions", "Ephemerides", "NmeaLog", "Observations", "Pixels", "SatellitePositions",
    "Skyline", "TimeMatch", "Visibility", "FrameRef", "Frame", "FrameOutput", "BatchSummary", "BatchError", "Mapper",
}


def public_callables() -> list[tuple[str, Callable[..., Any]]]:
    out = []
    for m in MODULES:
        short = m.__name__.split(".")[-1]
        for n in m.__all__:
            f = getattr(m, n)
            if n in SKIP or not callable(f) or n.isupper():
                continue
            out.append((f"{short}.{n}", f))
    return out


# ------------------------------------------------------------------ values

INT_GARBAGE: list[Any] = [0, -1, 1, 2, 3, 7, 255, 256, 2**31, 2**31 - 1, 2**32, 2**63, -2**63, 10**30, -10**30,
                          True, False, 0.5, 1.0, float("nan"), float("inf"), -float("inf"), np.int64(3),
                          np.uint8(200), np.float32(2.0), "3", None, [1], (), 1e300]
FLOAT_GARBAGE: list[Any] = [0.0, -0.0, 1.0, -1.0, 0.5, 1e-300, 1e300, -1e300, float("nan"), float("inf"),
                            -float("inf"), 2**63, 10**30, -10**30, 0, 1, 3, True, np.float32("nan"),
                            np.float64(2.5), "0.5", None, [0.5], complex(1, 1), 255.0, 1e-12]
ANY_GARBAGE: list[Any] = [None, 0, -1, 1.5, float("nan"), "x", "", b"\x00", [], [[1, 2], [3]], {}, object(),
                          np.int64(3), True, (1, 2, 3), np.zeros(0), np.zeros((2, 2)), 2**63]


def _pick(rng: np.random.Generator, pool: list[Any]) -> Any:
    return pool[int(rng.integers(len(pool)))]


def _shape2(rng: np.random.Generator) -> tuple[int, int]:
    r = rng.random()
    if r < 0.05:
        return (1, 1)
    if r < 0.1:
        return (1, int(rng.integers(1, 40)))
    if r < 0.15:
        return (int(rng.integers(1, 40)), 1)
    return (int(rng.integers(2, 48)), int(rng.integers(2, 48)))


def color_image(rng: np.random.Generator, shape: tuple[int, int] | None = None, channels: int = 3) -> np.ndarray:
    m, n = shape or _shape2(rng)
    dt = _pick(rng, [np.uint8, np.uint8, np.uint16, np.float32, np.float64])
    kind = rng.random()
    if np.dtype(dt).kind == "u":
        hi = np.iinfo(dt).max
        if kind < 0.15:
            return np.full((m, n, channels), _pick(rng, [0, hi, hi // 2]), dt)
        return rng.integers(0, hi + 1, (m, n, channels)).astype(dt)
    if kind < 0.15:
        return np.full((m, n, channels), _pick(rng, [0.0, 1.0, 0.5]), dt)
    return rng.random((m, n, channels)).astype(dt)


def garbage_array(rng: np.random.Generator, base: np.ndarray | None = None) -> Any:
    """A degenerate or invalid variant of an array argument."""
    b = base if isinstance(base, np.ndarray) and base.size else color_image(rng)
    try:
        return _garbage_array(rng, b)
    except (IndexError, ValueError, TypeError, OverflowError):
        return np.full(b.shape, np.nan)


def _garbage_array(rng: np.random.Generator, b: np.ndarray) -> Any:
    c = int(rng.integers(22))
    if c == 0:
        return b[:0]
    if c == 1:
        x = b.astype(np.float64)
        x.flat[int(rng.integers(x.size))] = float("nan")
        return x
    if c == 2:
        x = b.astype(np.float64)
        x.flat[int(rng.integers(x.size))] = _pick(rng, [float("inf"), -float("inf"), 1e300, -1e300, -0.5, 1.5])
        return x
    if c == 3:
        return b.astype(bool)
    if c == 4:
        return b.astype(np.int64) - 3
    if c == 5:
        return b.astype(np.complex128)
    if c == 6:
        return b.astype(object)
    if c == 7:
        return b.tolist()
    if c == 8:
        return b[::-1, ::2]
    if c == 9:
        return b.astype(b.dtype.newbyteorder(">"))
    if c == 10:
        return b[..., None]
    if c == 11:
        return b.reshape(-1)
    if c == 12:
        return np.zeros((0, 0))
    if c == 13:
        return np.float16(b) if b.dtype.kind == "f" else b.astype(np.int8)
    if c == 14:
        return np.concatenate([b, b[..., :1]], axis=-1) if b.ndim == 3 else b[:, :, None].repeat(2, 2)
    if c == 15:
        return b.astype(np.float32) * np.float32(1e38)
    if c == 16:
        return np.asarray(b, dtype=np.uint32) * np.uint32(2**20)
    if c == 17:
        return "not an array"
    if c == 18:
        return None
    if c == 19:
        return b.transpose()
    if c == 20:
        return b.astype(np.longdouble)
    return np.broadcast_to(b.reshape(-1)[:1], b.shape)


def label_image(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    r = rng.random()
    if r < 0.1:
        lab = np.zeros(shape, np.int64)
        lab.flat[0] = _pick(rng, [2**32 - 1, 2**31, 10**6, 5000, 2**40 if rng.random() < 0.5 else -1])
        return lab
    k = int(rng.integers(1, 12))
    return rng.integers(0, k, shape).astype(_pick(rng, [np.uint32, np.int32, np.uint8, np.int64, np.uint64]))


def bool_mask(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    r = rng.random()
    if r < 0.1:
        return np.zeros(shape, bool)
    if r < 0.2:
        return np.ones(shape, bool)
    return rng.random(shape) < rng.random()


# -------------------------------------------------- arguments by parameter name

IMAGE_NAMES = {"image", "frame", "primary", "secondary", "reference", "moving", "fused", "a", "b"}
MASK_NAMES = {"mask", "roi", "truth", "outside", "sky", "pred", "valid", "dark", "high", "low", "seeds_mask"}


def _special(name: str, rng: np.random.Generator, shape: tuple[int, int]) -> dict[str, Any]:
    """Plausible base arguments of functions whose inputs have structure."""
    img = color_image(rng, shape)
    if name == "edges.hough_line_peaks":
        h, a, d = edges.hough_line(rng.random(shape) < 0.2)
        return {"hspace": h, "angles": a, "dists": d}
    if name in ("edges.hough_line_points",):
        return {"rho": float(rng.normal(0, 10)), "theta": float(rng.normal()), "shape": shape}
    if name in ("edges.fit_line", "edges.refine_line"):
        pts = rng.normal(0, 10, (int(rng.integers(1, 30)), 2))
        return {"points": pts, "rows": pts[:, 0], "cols": pts[:, 1]}
    if name == "edges.edge_points":
        return {"edges": rng.random(shape) < 0.3}
    if name.startswith("pyramid.") and name != "pyramid.pyr_down" and name != "pyramid.pyr_up":
        p = pyramid.gaussian_pyramid(img.astype(np.float32), 2, channel_axis=-1) if name == "pyramid.collapse_pyramid" else None
        return {"pyramid": p, "channel_axis": -1}
    if name in ("threshold.otsu_threshold", "threshold.separability", "threshold.recursive_otsu",
                "threshold.smooth_histogram", "threshold.count_peaks"):
        return {"hist": rng.integers(0, 50, 256), "image": rng.integers(0, 256, shape).astype(np.uint8),
                "thresholds": (int(rng.integers(1, 255)),), "t": int(rng.integers(1, 255))}
    if name in ("sky.bhattacharyya",):
        return {"a": rng.random((3, 8)), "b": rng.random((4, 8))}
    if name in ("sky.msrc", "sky.knn"):
        s = rng.random((3, 6))
        return {"similarity_sky": s[:, :3], "similarity_other": s[:, 3:], "similarity": s,
                "sky": rng.random(6) < 0.5}
    if name in ("exposure.exposure_ratio", "exposure.next_exposure_value", "exposure.secondary_exposure_value",
                "exposure.exposure_time", "exposure.exposure_value"):
        return {"ev": float(rng.normal(10, 3)), "brightness": float(rng.random()), "target": 0.5,
                "ev_primary": 10.0, "ev_secondary": 8.0, "f_number": 2.8, "exposure_time": 0.01}
    if name == "exposure.intensity_mapping":
        return {"luma_primary": rng.random(shape), "luma_secondary": rng.random(shape)}
    if name == "exposure.fusion_weights":
        return {"activity_primary": rng.random(shape), "activity_secondary": rng.random(shape)}
    if name == "geometry.warp_homography":
        return {"matrix": np.eye(3) + rng.normal(0, 0.01, (3, 3))}
    if name == "regions.merge_regions":
        return {"pairs": rng.integers(0, 4, (int(rng.integers(0, 5)), 2))}
    if name == "regions.seeded_region_growing":
        seeds = np.zeros(shape, np.int32)
        seeds.flat[rng.integers(0, seeds.size, 3)] = [1, 2, 3]
        return {"seeds": seeds}
    if name in ("texture.sdh_features",):
        u8 = rng.integers(0, 256, (*shape, 3)).astype(np.uint8)
        return {"codes": texture.sdh(u8, channel_axis=-1)} if rng.random() < 0.8 else {}
    if name == "instrument.overlay":
        big = color_image(rng, (max(8, shape[0]), max(8, shape[1])))
        return {"image": big, "result": instrument.segment(big)}
    if name == "instrument.field_of_view":
        return {"dark": rng.random(shape) < 0.2}
    if name in ("metrics.segmentation_scores", "metrics.confusion", "metrics.recall", "metrics.precision",
                "metrics.f1_score", "metrics.accuracy", "metrics.mcc"):
        return {"pred": bool_mask(rng, shape), "truth": bool_mask(rng, shape)}
    if name in ("metrics.mef_ssim", "metrics.mef_ms_ssim"):
        return {"images": [img, color_image(rng, shape)], "fused": img}
    if name == "sky.block_folds":
        return {"n": int(rng.integers(1, 20))}
    if name == "sky.descriptor_info":
        return {"name": _pick(rng, list(sky.DESCRIPTORS))}
    if name in ("sky.region_descriptors",):
        return {"descriptor": _pick(rng, ["rgb", "affine", "rgb+lbp", "lbp", "c1c2c3", "sdh"])}
    if name == "color.invariant":
        return {"name": _pick(rng, list(color.INVARIANTS))}
    if name.startswith("gnss."):
        return _gnss_special(name, rng, shape)
    if name.startswith("batch."):
        return _batch_special(name, rng, shape)
    if name == "io.imread":
        return {"path": os.devnull}
    if name == "io.imwrite":
        return {"path": os.path.join(tempfile.gettempdir(), f"chromaseg-fuzz-{os.getpid()}.png")}
    return {}


NMEA_GSV = [
    "$GPGSV,3,1,11,03,03,111,00,04,15,270,00,06,01,010,00,13,06,292,00*74",
    "$GPGSV,3,2,11,14,25,170,00,16,57,208,39,18,67,296,40,19,40,246,00*74",
    "$GPGSV,3,3,11,22,42,067,42,24,14,311,43,27,05,244,00,,,,*4D",
    "$GLGSV,1,1,04,65,45,120,35,66,-5,200,,72,80,010,41,81,20,300,30,1*63",
    "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A",
    "$GAGSV,1,1,02,07,33,045,38,12,71,133,44,7*78",
]


def _nmea_text(rng: np.random.Generator) -> str:
    lines = [NMEA_GSV[int(rng.integers(len(NMEA_GSV)))] for _ in range(int(rng.integers(0, 12)))]
    out = []
    for ln in lines:
        r = rng.random()
        if r < 0.15:
            ln = ln[: int(rng.integers(len(ln)))]
        elif r < 0.3:
            i = int(rng.integers(len(ln)))
            ln = ln[:i] + _pick(rng, ["9" * 30, "-", ",,,,", "*", "\x00", "nan", "1e309", "$"]) + ln[i + 1:]
        elif r < 0.4:
            ln = ln.replace("GP", _pick(rng, ["XX", "GB", "BD", "GQ", "GN", ""]), 1)
        out.append(ln)
    return "\r\n".join(out)


RINEX_NAV_HEAD = (
    "     3.04           N: GNSS NAV DATA    M: MIXED            RINEX VERSION / TYPE\n"
    "                                                            END OF HEADER\n"
    "G01 2022 01 01 00 00 00 1.234567890123E-04-1.136868377216E-12 0.000000000000E+00\n"
    "     1.000000000000E+01 2.000000000000E+01 4.000000000000E-09 1.000000000000E+00\n"
    "     1.000000000000E-06 5.000000000000E-03 8.000000000000E-06 5.153700000000E+03\n"
    "     5.184000000000E+05 1.000000000000E-08 2.000000000000E+00-1.000000000000E-08\n"
    "     9.600000000000E-01 2.000000000000E+02 1.000000000000E+00-8.000000000000E-09\n"
    "     1.000000000000E-10 1.000000000000E+00 2.190000000000E+03 0.000000000000E+00\n"
    "     2.000000000000E+00 0.000000000000E+00 1.000000000000E-09 1.000000000000E+01\n"
    "     5.184000000000E+05 4.000000000000E+00\n"
)


def _mutate_text(rng: np.random.Generator, t: str) -> str:
    b = _mutate(rng, t.encode())
    return b.decode("latin-1")


def _gnss_special(name: str, rng: np.random.Generator, shape: tuple[int, int]) -> dict[str, Any]:
    m = max(shape)
    cam = gnss.RadialCamera(m, m, cx=(m - 1) / 2, cy=(m - 1) / 2, focal=m / np.pi, heading=float(rng.uniform(0, 360)))
    k = int(rng.integers(0, 12))
    sats = gnss.Satellites(time=np.zeros(k), system=np.array(["G"] * k), prn=np.arange(k),
                           azimuth=rng.uniform(0, 360, k), elevation=rng.uniform(-10, 90, k), cn0=rng.uniform(0, 50, k))
    tmp = tempfile.mkdtemp(prefix="chromaseg-fuzz-gnss-")
    path = os.path.join(tmp, "f.txt")
    text = _mutate_text(rng, _pick(rng, [RINEX_NAV_HEAD, "\n".join(NMEA_GSV), "%YAML:1.0\nK: !!opencv-matrix\n",
                                          "<opencv_storage><poly>1 2 3</poly></opencv_storage>", "#polynomial\n5 1 2"]))
    with open(path, "w", encoding="latin-1") as fh:
        fh.write(text)
    return {"sky_mask": bool_mask(rng, (m, m)), "camera": cam, "satellites": sats, "text": _nmea_text(rng),
            "path": path, "frame_times": rng.uniform(0, 100, 5), "epoch_times": np.sort(rng.uniform(0, 100, 7)),
            "satellite": rng.normal(0, 2e7, (k, 3)), "receiver": np.array([-3.9e6, 3.4e6, 3.7e6]),
            "latitude": rng.uniform(-90, 90, 3), "longitude": rng.uniform(-180, 180, 3), "height": rng.uniform(0, 100, 3),
            "width": m, "height_": m}


def _batch_special(name: str, rng: np.random.Generator, shape: tuple[int, int]) -> dict[str, Any]:
    tmp = tempfile.mkdtemp(prefix="chromaseg-fuzz-batch-")
    files = []
    for k in range(int(rng.integers(0, 4))):
        p = os.path.join(tmp, f"f{k}.png")
        raw = png_header(8, 8) if rng.random() < 0.3 else None
        if raw is None:
            io.imwrite(p, rng.integers(0, 256, (*shape, 3)).astype(np.uint8))
            if rng.random() < 0.3:
                b = open(p, "rb").read()
                open(p, "wb").write(_mutate(rng, b))
        else:
            open(p, "wb").write(raw)
        files.append(p)
    if rng.random() < 0.2:
        fake = os.path.join(tmp, "v.mp4")
        open(fake, "wb").write(bytes(rng.integers(0, 256, 300).astype(np.uint8)))
        files.append(fake)
    items = _pick(rng, [files, [tmp], [os.path.join(tmp, "*.png")], [os.path.join(tmp, "missing.png")], files + [tmp]])
    out = os.path.join(tmp, "out")

    def process(frame: Any) -> Any:
        return batch.FrameOutput(images={"m": frame.image[..., 0] > 128}, row={"mean": float(frame.image.mean())})

    refs = batch.frame_refs(files) if files and rng.random() < 0.5 else None
    return {"items": items, "paths": items, "path": _pick(rng, [os.path.join(tmp, "w.txt"), out, tmp]),
            "folder": tmp, "output": out, "process": process,
            "frames": batch.iter_frames(files) if files else iter(()),
            "ref": refs[0] if refs else _pick(rng, files or [tmp]), "text": "x", "image": rng.random(shape) < 0.5,
            "streams": [], "total": None}


def _base_value(pname: str, rng: np.random.Generator, shape: tuple[int, int], img: np.ndarray) -> Any:
    if pname in IMAGE_NAMES:
        return img
    if pname in MASK_NAMES:
        return bool_mask(rng, shape)
    if pname == "labels":
        return label_image(rng, shape)
    if pname in ("images",):
        return [img, color_image(rng, shape)]
    if pname in ("masks",):
        return [bool_mask(rng, shape), bool_mask(rng, shape)]
    if pname in ("points",):
        return rng.normal(0, 10, (8, 2))
    if pname in ("angles", "theta"):
        return np.linspace(-1.5, 1.5, 30)
    return None


def _garbage_for(default: Any, rng: np.random.Generator, current: Any) -> Any:
    if isinstance(default, bool):
        return _pick(rng, [True, False, 0, 1, None, "yes", np.bool_(True), 2])
    if isinstance(default, int):
        return _pick(rng, INT_GARBAGE)
    if isinstance(default, float):
        return _pick(rng, FLOAT_GARBAGE)
    if isinstance(default, str):
        return _pick(rng, ["", "nonsense", default.upper(), None, 1, default + " "])
    if isinstance(default, tuple):
        return _pick(rng, [(), (1,), (float("nan"),) * max(1, len(default)), (2**63,) * max(1, len(default)),
                           tuple(-x if isinstance(x, (int, float)) else x for x in default), "ab", None])
    if isinstance(current, (np.ndarray, list)) or default is None:
        if rng.random() < 0.6:
            return garbage_array(rng, current if isinstance(current, np.ndarray) else None)
        return _pick(rng, ANY_GARBAGE + INT_GARBAGE[:8] + FLOAT_GARBAGE[:8])
    return _pick(rng, ANY_GARBAGE)


def api_case(seed: int) -> tuple[str, Callable[[], Any]]:
    rng = np.random.default_rng(seed)
    targets = public_callables()
    name, f = targets[seed % len(targets)]
    shape = _shape2(rng)
    img = color_image(rng, shape)
    special = _special(name, rng, shape)
    try:
        sig = inspect.signature(f)
    except (TypeError, ValueError):
        return name, lambda: None
    kwargs: dict[str, Any] = {}
    params = [p for p in sig.parameters.values() if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD) and p.name != "self"]
    defaults: dict[str, Any] = {}
    for p in params:
        d = None if p.default is inspect.Parameter.empty else p.default
        defaults[p.name] = d
        if p.name in special:
            kwargs[p.name] = special[p.name]
        elif p.default is inspect.Parameter.empty:
            kwargs[p.name] = _base_value(p.name, rng, shape, img)
    n_mut = int(rng.choice([0, 1, 1, 1, 2, 3]))
    for _ in range(n_mut):
        if not params:
            break
        p = params[int(rng.integers(len(params)))]
        kwargs[p.name] = _garbage_for(defaults[p.name], rng, kwargs.get(p.name))
    desc = name + "(" + ", ".join(f"{k}={_short(v)}" for k, v in kwargs.items()) + ")"
    return desc, lambda: f(**kwargs)


def _short(v: Any) -> str:
    if isinstance(v, np.ndarray):
        return f"<{v.dtype} {v.shape}>"
    r = repr(v)
    return r if len(r) < 40 else r[:37] + "..."


# ------------------------------------------------------------- methods

def method_case(seed: int) -> tuple[str, Callable[[], Any]]:
    """Methods of the stateful objects, after a valid construction."""
    rng = np.random.default_rng(seed)
    shape = (int(rng.integers(8, 40)), int(rng.integers(8, 40)))
    img = color_image(rng, shape)
    which = seed % 8
    bad = _pick(rng, ANY_GARBAGE + [garbage_array(rng, img) for _ in range(3)])
    if which == 0:
        lab = label_image(rng, shape)
        thr, area = _pick(rng, FLOAT_GARBAGE), _pick(rng, INT_GARBAGE)
        return "RegionGraph.merge_similar", lambda: regions.region_graph(lab, img).merge_similar(thr, min_area=area)
    if which in (1, 2):
        desc = _pick(rng, ["rgb", "lbp", bad])
        h = rng.random((4, 4096)).astype(np.float32)
        arg = _pick(rng, [h, garbage_array(rng, h), bad])
        lab = _pick(rng, [rng.random(4) < 0.5, bad, np.ones(4)])
        sub = _pick(rng, [np.ones(4), bad, [0, 9], np.array([True]), [-5], np.array([0, 1])])

        def db_case() -> Any:
            db = sky.LearningDatabase(desc, {})
            db.add(h, rng.random(4) < 0.5)
            if which == 1:
                db.add(arg, lab)
                return db.hist
            return db.subset(sub).hist

        return f"LearningDatabase.{'add' if which == 1 else 'subset'}", db_case
    if which == 3:
        kw = _pick(rng, [{}, {"k": _pick(rng, INT_GARBAGE)}, {"descriptor": bad}, {"min_size": _pick(rng, INT_GARBAGE)},
                         {"purity": _pick(rng, FLOAT_GARBAGE)}, {"refine": bad}])
        m = bool_mask(rng, shape)
        test = _pick(rng, [img, garbage_array(rng, img)])
        return f"SkyClassifier({_short(kw)}).fit+predict", lambda: sky.SkyClassifier(**kw).fit([img], [m]).predict(test)
    if which == 4:
        kw = _pick(rng, [{}, {"params": bad}, {"margin": _pick(rng, FLOAT_GARBAGE)}])
        frames = [img, color_image(rng, (shape[0] + 3, shape[1])), garbage_array(rng, img)]

        def track() -> Any:
            t = instrument.InstrumentTracker(**kw)
            return [t.update(fr) for fr in frames]

        return f"InstrumentTracker({_short(kw)}).update", track
    if which == 5:
        kw = _pick(rng, [{}, {"params": bad}])
        sec = _pick(rng, [color_image(rng, shape), garbage_array(rng, img)])
        return f"ExposureFuser({_short(kw)}).process", lambda: exposure.ExposureFuser(**kw).process(img, sec)
    if which == 6:
        fields = list(instrument.InstrumentParams.__dataclass_fields__)
        field = _pick(rng, fields)
        val = _pick(rng, INT_GARBAGE + FLOAT_GARBAGE + ANY_GARBAGE)
        return f"InstrumentParams({field}={_short(val)})", lambda: instrument.segment(
            img, instrument.InstrumentParams().replace(**{field: val}))
    fields = list(exposure.FusionParams.__dataclass_fields__)
    field = _pick(rng, fields)
    val = _pick(rng, INT_GARBAGE + FLOAT_GARBAGE + ANY_GARBAGE)
    sec = color_image(rng, shape)
    return f"FusionParams({field}={_short(val)})", lambda: exposure.fuse(img, sec, exposure.FusionParams(**{field: val}))


# ----------------------------------------------------------------- files

def _chunk(t: bytes, d: bytes) -> bytes:
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))


def png_header(w: int, h: int, depth: int = 8, ctype: int = 2, interlace: int = 0, idat: bytes = bytes(16)) -> bytes:
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, ctype, 0, 0, interlace))
            + _chunk(b"IDAT", zlib.compress(idat)) + _chunk(b"IEND", b""))


def tiff_header(w: int, h: int) -> bytes:
    entries = [(256, 4, 1, w), (257, 4, 1, h), (258, 3, 1, 8), (259, 3, 1, 1), (262, 3, 1, 1),
               (273, 4, 1, 8), (277, 3, 1, 1), (278, 4, 1, h), (279, 4, 1, 16)]
    ifd = struct.pack("<H", len(entries)) + b"".join(struct.pack("<HHII", *e) for e in entries) + b"\0\0\0\0"
    return b"II*\0" + struct.pack("<I", 8 + 16) + bytes(16) + ifd


def _valid_file(rng: np.random.Generator, kind: str, tmp: str) -> bytes:
    img = color_image(rng, (int(rng.integers(1, 24)), int(rng.integers(1, 24))))
    if img.dtype.kind == "f":
        img = (img * 255).astype(np.uint8)
    if kind == "png":
        p = os.path.join(tmp, "v.png")
        io.imwrite(p, img)
        return open(p, "rb").read()
    import cv2  # the test extra: JPEG and TIFF writers for the corpus

    ok, buf = cv2.imencode("." + kind, np.ascontiguousarray(img[..., ::-1]))
    return bytes(buf) if ok else b""


def _mutate(rng: np.random.Generator, b: bytes) -> bytes:
    a = bytearray(b)
    for _ in range(int(rng.integers(1, 6))):
        if not a:
            break
        op = int(rng.integers(4))
        i = int(rng.integers(len(a)))
        if op == 0:
            a[i] = int(rng.integers(256))
        elif op == 1:
            del a[i:]
        elif op == 2:
            a[i:i] = bytes(rng.integers(0, 256, int(rng.integers(1, 16))).astype(np.uint8))
        else:
            a[i:i + 4] = _pick(rng, [b"\xff\xff\xff\xff", b"\x7f\xff\xff\xff", b"\x00\x00\x00\x00", b"\x00\x01\x00\x00"])
    return bytes(a)


def file_case(seed: int, tmp: str) -> tuple[str, Callable[[], Any]]:
    rng = np.random.default_rng(seed)
    path = os.path.join(tmp, f"f{seed}")
    which = seed % 10
    if which == 0:
        w, h = int(_pick(rng, [100000, 65535, 2**31 - 1, 46341, 9000])), int(_pick(rng, [100000, 65535, 1, 9000]))
        data = png_header(w, h, depth=_pick(rng, [8, 16]), ctype=_pick(rng, [0, 2, 4, 6]), interlace=_pick(rng, [0, 1]))
    elif which == 1:
        data = tiff_header(int(_pick(rng, [10**5, 10**6, 2**32 - 1])), int(_pick(rng, [10**5, 10**6, 7])))
    elif which == 2:
        data = _mutate(rng, png_header(int(rng.integers(1, 3000)), int(rng.integers(1, 3000))))
    elif which in (3, 4):
        data = _mutate(rng, _valid_file(rng, "png", tmp))
    elif which == 5:
        data = _mutate(rng, _valid_file(rng, "jpg", tmp))
    elif which == 6:
        data = _mutate(rng, _valid_file(rng, "tiff", tmp))
    elif which == 7:
        data = bytes(rng.integers(0, 256, int(rng.integers(0, 200))).astype(np.uint8))
    else:
        return model_case(rng, path)
    with open(path, "wb") as fh:
        fh.write(data)
    mode = _pick(rng, ["rgb", "gray", "unchanged"])
    return f"io.imread(<{len(data)} bytes, kind {which}>, mode={mode})", lambda: io.imread(path, mode=mode)


def _npz(path: str, **arrays: Any) -> None:
    np.savez(path, **arrays)


def model_case(rng: np.random.Generator, path: str) -> tuple[str, Callable[[], Any]]:
    """Valid, damaged and hostile learning-database / model files."""
    d = os.path.dirname(path)
    good = os.path.join(d, "good.npz")
    if not os.path.exists(good):
        clf = sky.SkyClassifier()
        m = np.zeros((32, 32), bool)
        m[:16] = True
        g = np.random.default_rng(0)
        im = np.where(m[..., None], [90, 140, 230], [60, 70, 50]).astype(np.uint8) + g.integers(0, 9, (32, 32, 3)).astype(np.uint8)
        clf.fit([im], [m])
        clf.save(good)
    raw = open(good, "rb").read()
    which = int(rng.integers(8))
    target = path + ".npz"
    if which == 0:
        open(target, "wb").write(_mutate(rng, raw))
    elif which == 1:
        _npz(target, header=np.frombuffer(_pick(rng, [b"[]", b"null", b"{", b"\xff\xfe", b'{"format": 1}']), np.uint8))
    elif which == 2:
        with np.load(good, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        hdr = json.loads(bytes(arrays["header"]).decode())
        key = _pick(rng, list(hdr))
        hdr[key] = _pick(rng, [None, "x", [], {}, -1, 1e300, 2**70, {"a": 1}, float("nan")])
        if "settings" in hdr and rng.random() < 0.5 and isinstance(hdr["settings"], dict):
            sk = _pick(rng, list(hdr["settings"]) or ["k"])
            hdr["settings"][sk] = _pick(rng, [1e300, -5, None, "x", 2**64, float("inf"), [1]])
        arrays["header"] = np.frombuffer(json.dumps(hdr, allow_nan=True).encode(), np.uint8)
        _npz(target, **arrays)
    elif which == 3:
        with np.load(good, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        key = _pick(rng, list(arrays))
        arrays[key] = _pick(rng, [np.zeros((2, 2), dtype=[("a", "f4")]), np.zeros(3, np.complex64),
                                  np.array([np.nan] * 4), np.zeros((1, 1, 1)), np.array(["s"]), np.zeros(0)])
        _npz(target, **arrays)
    elif which == 4:
        # an .npy member whose header declares a huge shape
        buf = _pyio.BytesIO()
        import zipfile

        hdr = "{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000000,), }"
        hdr = hdr + " " * (118 - len(hdr)) + "\n"
        npy = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(hdr)) + hdr.encode()
        with zipfile.ZipFile(buf, "w") as zf:
            with np.load(good, allow_pickle=False) as z:
                for k in z.files:
                    if k != "hist":
                        b2 = _pyio.BytesIO()
                        np.save(b2, z[k])
                        zf.writestr(k + ".npy", b2.getvalue())
            zf.writestr("hist.npy", npy)
        open(target, "wb").write(buf.getvalue())
    elif which == 5:
        open(target, "wb").write(raw[: int(rng.integers(len(raw)))])
    elif which == 6:
        # pickled object arrays must never be loaded
        np.save(target[:-4] + ".npy", np.array([object()], dtype=object), allow_pickle=True)
        target = target[:-4] + ".npy"
    else:
        open(target, "wb").write(raw)
    loader = _pick(rng, ["clf", "db"])

    def run() -> Any:
        if loader == "clf":
            c = sky.SkyClassifier.load(target)
            return c.predict(np.full((16, 16, 3), 128, np.uint8))
        return sky.LearningDatabase.load(target)

    return f"model file kind {which} via {loader}", run


# ------------------------------------------------------------------- CLI

def cli_case(seed: int, tmp: str) -> tuple[str, list[str]]:
    rng = np.random.default_rng(seed)
    img = os.path.join(tmp, "in.png")
    if not os.path.exists(img):
        io.imwrite(img, color_image(np.random.default_rng(1), (24, 32)).astype(np.float64).clip(0, 1))
    tiny = os.path.join(tmp, "tiny.png")
    if not os.path.exists(tiny):
        io.imwrite(tiny, np.zeros((1, 1, 3), np.uint8))
    bad = os.path.join(tmp, "bad.png")
    if not os.path.exists(bad):
        open(bad, "wb").write(b"\x89PNG garbage")
    big = os.path.join(tmp, "big.png")
    if not os.path.exists(big):
        open(big, "wb").write(png_header(100000, 100000))
    afile = os.path.join(tmp, "afile")
    open(afile, "w").close()
    files = [img, tiny, bad, big, os.devnull, tmp, os.path.join(tmp, "missing.png"), ""]
    outs = [os.path.join(tmp, f"out{seed % 7}"), afile, "/proc/forbidden/x", os.path.join(afile, "sub")]
    cmd = int(rng.integers(6))
    f = lambda: _pick(rng, files)  # noqa: E731
    o = _pick(rng, outs)
    extra: list[str] = []
    if rng.random() < 0.4:
        extra += ["--threads", str(_pick(rng, [0, -1, 1, 2, 100000, "x", "1.5"]))]
    if cmd == 0:
        argv = ["demo", "--output", o] + (["--image", f()] if rng.random() < 0.7 else [])
    elif cmd == 1:
        argv = ["instrument", f(), f(), "--output", o] + (["--track"] if rng.random() < 0.5 else [])
        if rng.random() < 0.4:
            argv += ["--set", _pick(rng, ["q=nan", "nonsense=1", "sigma_iterations=99999999999", "q", "=", "q=-1"])]
    elif cmd == 2:
        argv = ["fuse", "--primary", f(), "--secondary", f(), "--output", o]
        if rng.random() < 0.5:
            argv += ["--skip-below", str(_pick(rng, ["nan", "-1", "inf", "2", "0.01", "x"]))]
    elif cmd == 3:
        argv = ["sky", "train", "--images", f(), "--masks", f(), "--model", os.path.join(_pick(rng, outs), "m.npz")]
        if rng.random() < 0.5:
            argv += ["--set", _pick(rng, ["anything=1", "k=0", "k=nan", "min_size=1e300", "k"])]
    elif cmd == 4:
        argv = ["sky", _pick(rng, ["classify", "evaluate"]), f(), "--model", _pick(rng, files), "--output", o]
    else:
        argv = [_pick(rng, ["", "nonsense", "--version", "-h", "sky"])]
    return " ".join(argv), extra + argv if extra and argv[0] else argv


__all__ = ["api_case", "method_case", "file_case", "cli_case", "public_callables"]
_ = chromaseg
