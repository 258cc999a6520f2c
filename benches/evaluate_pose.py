#!/usr/bin/env python3
"""Evaluate the instrument's 3-D axis and insertion point (issue 19).

Two parts.

*Synthetic*, exact ground truth: the renderer of
``tests/test_instrument_pose.py`` (the cylinder's contour generators
projected through K, edge pixels every 2 px with Gaussian noise, lines fitted
by total least squares) gives the axis-pose error of
``instrument.cylinder_axis`` against the pixel noise, and pivoting sequences
with a known insertion point give the error of ``intersect_lines_2d``
(image), ``intersect_lines_3d`` (camera frame) and the online
``InsertionPointEstimator`` with outlier frames.

*Real* videos, no pose ground truth (``../shared/data/instrument``,
``endovis15_robotic`` and ``endovis15_rigid``, read in place, research
evaluation only): each video's frames in order through
``InstrumentTracker`` without and with the insertion-point constraint on the
line search (``axis_tolerance``); the line pairs are scored with
``benches/evaluate_instrument.py``'s shaft rule (both lines within 5 deg and
5 px of the shaft mask's boundary), and the stability of the online
insertion point across frames is reported. The sets give no intrinsics: a
nominal pinhole K (70 deg horizontal field of view, principal point at the
centre) and nominal shaft radii are assumed, for the stability of the 3-D
figures only.

Usage:
    python benches/evaluate_pose.py [--data ../shared/data/instrument]
        [--markdown docs/evaluation.md]   (rewrites only its section `instrument-pose`)
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))

import chromaseg  # noqa: E402
from chromaseg import instrument, io  # noqa: E402
from evaluate_instrument import line_scores, shaft_components  # noqa: E402

SETS = {"endovis15_robotic": 4.0, "endovis15_rigid": 2.5}   # nominal shaft radius (mm): 8 mm da Vinci, 5 mm rigid


# ------------------------------------------------------------------ synthetic


def synthetic(trials: int) -> dict[str, Any]:
    import test_instrument_pose as T  # the tests' renderer (exact geometry)

    K = T.K
    out: dict[str, Any] = {"noise": [], "line_noise": []}

    def ends_noise(ln: Any, sigma: float, rng: np.random.Generator) -> Any:
        # each segment end moved by N(0, σ) normal to the line: a line error of σ at its ends
        p0, p1 = np.array(ln.p0), np.array(ln.p1)
        t = (p1 - p0) / np.linalg.norm(p1 - p0)
        n = np.array([-t[1], t[0]])
        return T.fit_line(np.array([p0 + rng.normal(0, sigma) * n, p1 + rng.normal(0, sigma) * n]))

    for key, sigma in [("noise", s) for s in (0.0, 0.25, 0.5, 1.0, 2.0)] + [("line_noise", s) for s in (0.25, 0.5, 1.0)]:
        rng = np.random.default_rng(0)
        ang, pos, ne = [], [], 0
        for _ in range(trials):
            P, d = T.random_pose(rng)
            if key == "noise":
                a, b = T.render_pair(P, d, 4.0, -40.0, 40.0, sigma, rng)
            else:
                a, b = (ends_noise(ln, sigma, rng) for ln in T.render_pair(P, d, 4.0, -40.0, 40.0, 0.0, rng))
            ax = instrument.cylinder_axis((a, b), K, radius=4.0)
            if not ax.estimable:
                ne += 1
                continue
            ang.append(T.angle_deg(ax.direction, d))
            pos.append(100 * T.point_to_line(ax.point, P, d) / float(T.nearest_axis_point(P, d)[2]))
        out[key].append((sigma, np.median(ang), np.percentile(ang, 95), np.median(pos), np.percentile(pos, 95), ne))
    # pivots: 30 frames, 1 px, the insertion point outside the view
    W = T.W_TRUE
    truth = T.project(W[None])[0][::-1]
    rng = np.random.default_rng(1)
    e2, e3, eon = [], [], []
    for _ in range(trials // 4):
        pairs, _ = T.pivot_sequence(W, 30, 1.0, rng)
        axes = [instrument.cylinder_axis(p, K, radius=4.0) for p in pairs]
        lines = [a.image_axis for a in axes]
        e2.append(float(np.linalg.norm(instrument.intersect_lines_2d(lines).point - truth)))
        ip3 = instrument.intersect_lines_3d([a.point for a in axes], [a.direction for a in axes])
        e3.append(100 * float(np.linalg.norm(ip3.point - W)) / float(W[2]))
        est = instrument.InsertionPointEstimator()
        for i, ln in enumerate(lines):
            ln = ln.copy()
            if i % 5 == 4:
                ln[2] += rng.choice([-1, 1]) * rng.uniform(30, 300)   # 20 % outlier frames
            est.update(ln)
        eon.append(float(np.linalg.norm(est.point - truth)))
    out["pivot"] = {"truth": truth, "W": W, "n": len(e2),
                    "2d": (np.median(e2), np.percentile(e2, 95)), "3d": (np.median(e3), np.percentile(e3, 95)),
                    "online": (np.median(eon), np.percentile(eon, 95))}
    print("synthetic", out, flush=True)
    return out


# ----------------------------------------------------------------------- real


def videos(folder: Path) -> dict[str, list[Path]]:
    """Frames grouped by video (robotic ``test1_f025.png``, rigid ``OP1_img_01.png``), in order."""
    groups: dict[str, list[Path]] = {}
    for f in sorted((folder / "images").glob("*.png")):
        groups.setdefault(f.name.split("_")[0], []).append(f)
    for fs in groups.values():
        fs.sort(key=lambda f: int("".join(ch for ch in f.stem.split("_")[-1] if ch.isdigit()) or 0))
    return groups


def nominal_K(shape: tuple[int, int], fov_deg: float = 70.0) -> np.ndarray:
    h, w = shape
    f = 0.5 * w / math.tan(math.radians(fov_deg) / 2)
    return np.array([[f, 0.0, (w - 1) / 2], [0.0, f, (h - 1) / 2], [0.0, 0.0, 1.0]])


def run_set(folder: Path, radius: float, tolerances: list[float], min_shaft: int, found_angle: float,
            found_distance: float) -> dict[str, Any]:
    groups = videos(folder)
    configs: list[tuple[str, float | None]] = [("no constraint", None)] + [(f"constraint {t:g} px", t) for t in tolerances]
    found: dict[str, list[float]] = {c: [] for c, _ in configs}
    found_late: dict[str, list[float]] = {c: [] for c, _ in configs}
    changed = {c: 0 for c, _ in configs}
    constrained = {c: 0 for c, _ in configs}
    stab = []
    for vid, frames in groups.items():
        imgs = [io.imread(f) for f in frames]
        shafts = [shaft_components(io.imread(folder / "masks_shaft" / f.name, mode="gray") > 127, min_shaft)
                  for f in frames]
        K = nominal_K(imgs[0].shape[:2])
        cam = instrument.Intrinsics(K)
        ref_axes: list[Any] = []
        for name, tol in configs:
            tr = instrument.InstrumentTracker(axis_tolerance=tol)
            track = []
            for k, (img, comps) in enumerate(zip(imgs, shafts)):
                active = tr.insertion_point is not None
                constrained[name] += int(tr._hint() is not None)
                res = tr.update(img)
                track.append(tr.insertion_point)
                if tol is None:
                    ref_axes.append(res.lines)
                elif res.lines is not None and ref_axes[k] is not None and \
                        abs(res.lines.axis.rho - ref_axes[k].axis.rho) + abs(res.lines.axis.theta - ref_axes[k].axis.theta) > 1e-9:
                    changed[name] += 1
                if not comps:
                    continue
                ok = 0.0
                if res.lines is not None:
                    ang, dist, _, _ = line_scores(res.lines, comps)
                    ok = float(ang <= found_angle and dist <= found_distance)
                found[name].append(ok)
                if active:
                    found_late[name].append(ok)
            if tol is None:
                est = tr.insertion
                assert est is not None
                final = tr.insertion_point
                pts = np.array([p for p in track if p is not None])
                spread = float(np.sqrt(np.mean(np.sum((pts - np.array(final)) ** 2, axis=1)))) if final else math.nan
                cov = est.covariance
                sig = float(np.sqrt(np.max(np.linalg.eigvalsh(cov)))) if cov is not None else math.nan
                # per-frame 3-D axes (nominal K and radius) and the 3-D insertion point
                axes = [instrument.cylinder_axis(q, cam, radius=radius) for q in ref_axes if q is not None]
                axes = [a for a in axes if a.estimable]
                depth = [a.distance for a in axes]
                p3 = None
                if len(axes) >= 3:
                    ip3 = instrument.intersect_lines_3d([a.point for a in axes], [a.direction for a in axes],
                                                        threshold=5.0)
                    if ip3.estimable and ip3.point is not None and ip3.inliers is not None:
                        p3 = (ip3.point, int(ip3.inliers.sum()), float(np.sqrt(np.trace(ip3.covariance)))
                              if ip3.covariance is not None else math.nan)
                stab.append({"video": vid, "frames": len(frames), "pairs": sum(q is not None for q in ref_axes),
                             "accepted": est.n_accepted, "rejected": est.n_rejected,
                             "final": final, "spread": spread, "sigma": sig, "rms": est.rms,
                             "depth": (float(np.median(depth)) if depth else math.nan), "p3": p3,
                             "f": float(K[0, 0])})
                print(folder.name, vid, stab[-1], flush=True)
    rows = {}
    for name, _ in configs:
        rows[name] = {"found": float(np.mean(found[name])) if found[name] else math.nan, "n": len(found[name]),
                      "found_late": float(np.mean(found_late[name])) if found_late[name] else math.nan,
                      "n_late": len(found_late[name]), "changed": changed[name],
                      "constrained": constrained[name]}
        print(folder.name, name, rows[name], flush=True)
    return {"rows": rows, "stability": stab}


# ------------------------------------------------------------------- markdown


def _fmt_pt(p: Any) -> str:
    return "—" if p is None else f"({p[0]:.0f}, {p[1]:.0f})"


def markdown(syn: dict[str, Any], real: dict[str, dict[str, Any]], args: argparse.Namespace) -> str:
    L = [
        "<!-- generated by benches/evaluate_pose.py; do not edit by hand -->",
        "## Instrument 3-D axis and insertion point",
        "",
        "`chromaseg.instrument.cylinder_axis` (the shaft's axis from its two limbs, closed form), the",
        "robust intersections `intersect_lines_2d` / `intersect_lines_3d` and the online",
        "`InsertionPointEstimator` used by `InstrumentTracker` (issue 19).",
        "",
        f"Command: `python benches/evaluate_pose.py --markdown {args.markdown}`  ",
        f"chromaseg {chromaseg.__version__}, Python {platform.python_version()}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "",
        "### Synthetic: pose error against pixel noise",
        "",
        "The renderer of `tests/test_instrument_pose.py` (exact geometry: the cylinder's two contour",
        "generators projected through K = [[800, 0, 320], [0, 790, 240], [0, 0, 1]]), a shaft of radius",
        "4 mm whose point lies 60–140 mm in front of the camera, direction up to 60° out of the image",
        "plane, 80 mm of it visible; edge pixels every 2 px along each limb with Gaussian noise σ",
        f"normal to it, each limb a total-least-squares line. {args.trials} random poses per σ. Direction",
        "error: angle to the true axis; position error: distance from the estimated axis point to the",
        "true axis, in % of its depth. Target: ≤ 0.5° and ≤ 1 % at 0.5 px.",
        "",
        "| σ (px) | direction median (°) | direction 95 % (°) | position median (% depth) | position 95 % (% depth) | not estimable |",
        "|---|---|---|---|---|---|",
    ]
    for s, am, a95, pm, p95, ne in syn["noise"]:
        L.append(f"| {s:g} | {am:.3f} | {a95:.3f} | {pm:.3f} | {p95:.3f} | {ne} |")
    L += ["", "A harsher model, noise on the *lines* themselves: each segment end moved by N(0, σ) normal",
          "to the exact limb (the error of a line fitted to few, or correlated, edge pixels):", "",
          "| line σ (px) | direction median (°) | direction 95 % (°) | position median (% depth) | position 95 % (% depth) | not estimable |",
          "|---|---|---|---|---|---|"]
    for s, am, a95, pm, p95, ne in syn["line_noise"]:
        L.append(f"| {s:g} | {am:.3f} | {a95:.3f} | {pm:.3f} | {p95:.3f} | {ne} |")
    pv = syn["pivot"]
    W = pv["W"]
    L += [
        "",
        f"Pivoting sequences: the shaft's axis passes through the insertion point W = ({W[0]:g}, {W[1]:g}, {W[2]:g}) mm",
        f"(outside the view: its image is at (u, v) = ({pv['truth'][0]:.0f}, {pv['truth'][1]:.0f}) px), the tip",
        "wanders 80–120 mm in front of the camera, the last 70 mm of the shaft are visible; 30 frames with",
        f"σ = 1 px, {pv['n']} sequences. The online estimator also gets every fifth frame's axis moved by",
        "30–300 px (outlier frames). Target: within 2 px in the image from 30 frames at 1 px.",
        "",
        "| estimate | median error | 95 % error |",
        "|---|---|---|",
        f"| image point, `intersect_lines_2d` of the 30 axis images (px) | {pv['2d'][0]:.2f} | {pv['2d'][1]:.2f} |",
        f"| 3-D point, `intersect_lines_3d` of the 30 axes (% of W's depth) | {pv['3d'][0]:.2f} | {pv['3d'][1]:.2f} |",
        f"| image point, `InsertionPointEstimator`, 20 % outlier frames (px) | {pv['online'][0]:.2f} | {pv['online'][1]:.2f} |",
        "",
        "### Real videos: the tracker with and without the insertion-point constraint",
        "",
        "Each video's frames in order through `InstrumentTracker` (default configuration; the online",
        "insertion point from each frame's axis, the pair's bisector; warm-up 5 frames). With the",
        "constraint, while the point's 1-σ is at most 50 px (`max_sigma`), the line search prefers",
        "pairs whose axis passes within the tolerance of it (`segment_distance`: the equivalent offset",
        "at the axis segment's middle) and that have at least half the support of the best pair.",
        "*Shaft found*: `benches/evaluate_instrument.py`'s rule (both lines within",
        f"{args.found_angle:g}° and {args.found_distance:g} px of the shaft mask's boundary) on the frames with a shaft of at",
        f"least {args.min_shaft} px; *after warm-up*: only the frames after the estimate exists; *frames",
        "constrained*: frames (all, shaft or not) where the gate let the constraint act; *changed*:",
        "frames whose reported pair differs from the unconstrained run.",
        "",
        "No ground truth for the pose exists in these sets and no intrinsics are given: the 3-D",
        "columns assume a nominal pinhole K (70° horizontal field of view, principal point at the",
        "centre) and a nominal shaft radius (4 mm robotic, 2.5 mm rigid); they show stability, not",
        "accuracy. The robotic frames are 25 video frames (about 1 s) apart, the endoscope presumably",
        "static; the rigid frames are 40 images per operation of a hand-held laparoscope (the",
        "organisers' Readme calls them images, not a sequence), where a fixed image insertion point",
        "need not exist (without the camera's motion it is not observable; see",
        "`chromaseg._instrument_pose`).",
        "",
    ]
    for s, r in real.items():
        L += [f"#### {s}", "", "| tracker | shaft found | after warm-up | frames constrained | changed |",
              "|---|---|---|---|---|"]
        for name, row in r["rows"].items():
            fl = "—" if math.isnan(row["found_late"]) else f"{100 * row['found_late']:.0f} % of {row['n_late']}"
            L.append(f"| {name} | {100 * row['found']:.0f} % of {row['n']} | {fl} | {row['constrained']} | {row['changed']} |")
        L += ["", "Stability of the online insertion point (unconstrained run): final estimate (row, col) px,",
              "RMS distance of the running estimates after warm-up from the final one, the estimator's 1-σ",
              "(largest axis of its covariance), RMS distance of the accepted axes, frames accepted /",
              "rejected; median distance to the per-frame 3-D axis and the 3-D insertion point from",
              "`intersect_lines_3d` (nominal K and radius, mm; axes within 5 mm of it).", "",
              "| video | frames | pairs | insertion point (row, col) | running spread (px) | 1-σ (px) | axes RMS (px) | accepted / rejected | axis distance (mm) | 3-D point (mm), axes within 5 mm |",
              "|---|---|---|---|---|---|---|---|---|---|"]
        for st in r["stability"]:
            p3 = "—" if st["p3"] is None else f"({st['p3'][0][0]:.0f}, {st['p3'][0][1]:.0f}, {st['p3'][0][2]:.0f}), {st['p3'][1]}"
            L.append(f"| {st['video']} | {st['frames']} | {st['pairs']} | {_fmt_pt(st['final'])} | {st['spread']:.1f} | "
                     f"{st['sigma']:.1f} | {st['rms']:.1f} | {st['accepted']} / {st['rejected']} | {st['depth']:.0f} | {p3} |")
        L.append("")
    if real:
        L += ["**Reading** (of this run). The constraint changes few frames and the shaft-found rate does",
              "not drop on either set; it does not rise either. The robotic sequences are short (15 frames",
              "a second apart) and their shafts mostly translate across the image while rotating by a few",
              "degrees, so their axes are nearly parallel and the image insertion point is poorly",
              "determined (the estimator's 1-σ is tens to a hundred pixels): the gate keeps the constraint",
              "off most of the time. In video 1 the two instruments alternate as the reported pair and one",
              "estimator sees both: its point settles inside the image where the two shafts' axes cross,",
              "not at either insertion point; a per-instrument estimate needs per-instrument tracks, which",
              "the tracker does not keep. The rigid images are not a sequence from one fixed viewpoint and",
              "their running estimates wander by hundreds of pixels, as expected; their per-frame 3-D axes",
              "share no point (one to four axes within 5 mm of the fitted one). The 3-D figures rest on the",
              "nominal K and radius: they show scale and consistency, not accuracy.", ""]
    return "\n".join(L)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=HERE.parent.parent / "shared" / "data" / "instrument")
    ap.add_argument("--markdown", type=str, default=None)
    ap.add_argument("--trials", type=int, default=400)
    ap.add_argument("--tolerance", type=float, nargs="*", default=[10.0, 25.0])
    ap.add_argument("--sets", nargs="*", default=list(SETS))
    ap.add_argument("--min-shaft", type=int, default=500)
    ap.add_argument("--found-angle", type=float, default=5.0)
    ap.add_argument("--found-distance", type=float, default=5.0)
    args = ap.parse_args()
    syn = synthetic(args.trials)
    real = {}
    for s in args.sets:
        folder = args.data / s
        if not folder.is_dir():
            print(f"skip {s}: {folder} missing", file=sys.stderr)
            continue
        real[s] = run_set(folder, SETS[s], args.tolerance, args.min_shaft, args.found_angle, args.found_distance)
    if args.markdown:
        from docsection import write_section

        write_section(args.markdown, "instrument-pose", markdown(syn, real, args))


if __name__ == "__main__":
    main()
