"""GNSS line-of-sight evaluation: real constellations over real sky masks.

The satellites of the static RINEX files of taroz/ge-gnss-visibility (all
systems, every 30 s of the six minutes, at the receiver's position) are
placed over each ``fisheye_gnss`` frame (equidistant model from the lens
ROI, 180 degree field of view, four headings). The verdicts from the
predicted sky mask (``SkyClassifier()``, 5 contiguous-block cross-validation
as in benches/evaluate_sky.py) are compared with those from the
ground-truth mask, for satellites at elevations >= 10 degrees; the skylines
of both masks are compared per azimuth. Writes the ``gnss`` section of
docs/evaluation.md.

    python benches/evaluate_gnss.py [--data ../shared/data] [--cache DIR]
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

import chromaseg
from chromaseg import gnss, sky

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from docsection import write_section  # noqa: E402
from evaluate_sky import FOLDS, load_fisheye  # noqa: E402

POSITION = (35.667387, 139.791677, 2.0)  # the author's receiver (satellite_visibility_static.m)
HEADINGS = (0.0, 90.0, 180.0, 270.0)
MIN_EL = 10.0


def predicted_masks(imgs: list[np.ndarray], masks: list[np.ndarray], roi: np.ndarray, cache: Path | None) -> np.ndarray:
    """Sky masks of every frame predicted by a SkyClassifier trained on the other blocks."""
    f = cache / "gnss_pred_masks.npz" if cache else None
    if f is not None and f.exists():
        return np.load(f)["pred"]
    pred = np.zeros((len(imgs),) + masks[0].shape, bool)
    for test in sky.block_folds(len(imgs), FOLDS):
        held = set(test.tolist())
        clf = sky.SkyClassifier().fit([m for i, m in enumerate(imgs) if i not in held],
                                      [m for i, m in enumerate(masks) if i not in held], roi)
        for i in test:
            pred[i] = clf.predict(imgs[i], roi)
    if f is not None:
        f.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(f, pred=pred)
    return pred


def constellation(root: Path) -> tuple[gnss.Satellites, gnss.Observations]:
    base = root / "gnss" / "taroz_ge_gnss_visibility" / "static"
    nav = gnss.read_rinex_nav(base / "rover.nav")
    obs = gnss.read_rinex_obs(base / "rover.obs")
    epochs = np.unique(obs.time)
    t0 = epochs[0]
    sel = epochs[((epochs - t0).astype(np.int64) // 10**9) % 30 == 0]
    sats = gnss.satellites_from_nav(nav, POSITION, sel, healthy_only=False, min_elevation=MIN_EL)
    return gnss.with_cn0(sats, obs, max_offset=0.5), obs


def scores(truth_nlos: np.ndarray, pred_nlos: np.ndarray) -> tuple[float, float, float]:
    agree = float((truth_nlos == pred_nlos).mean())
    tp = float((truth_nlos & pred_nlos).sum())
    rec = tp / max(1.0, float(truth_nlos.sum()))
    prec = tp / max(1.0, float(pred_nlos.sum()))
    return agree, rec, prec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=str(HERE.parent.parent / "shared" / "data"))
    ap.add_argument("--cache", default=None, help="folder to keep the predicted masks between runs")
    ap.add_argument("--markdown", default=str(HERE.parent / "docs" / "evaluation.md"))
    args = ap.parse_args()
    root = Path(args.data)
    t_start = time.perf_counter()
    imgs, masks, roi = load_fisheye(root / "sky" / "fisheye_gnss")
    pred = predicted_masks(imgs, masks, roi, Path(args.cache) if args.cache else None)
    sats, obs = constellation(root)
    n_epochs = len(sats.epochs)
    truth_all, pred_all, cn0_all, el_all, margin_all = [], [], [], [], []
    sky_err: list[np.ndarray] = []
    sky_true: list[np.ndarray] = []
    per_heading: dict[float, list[tuple[np.ndarray, np.ndarray]]] = {h: [] for h in HEADINGS}
    for h in HEADINGS:
        cam = gnss.RadialCamera.from_roi(roi, model="equidistant", fov=180.0, heading=h)
        for i in range(len(imgs)):
            vt = gnss.classify_satellites(masks[i], cam, sats)
            vp = gnss.classify_satellites(pred[i], cam, sats)
            inside = vt.verdict != gnss.OUTSIDE
            tn, pn = vt.nlos[inside], vp.nlos[inside]
            truth_all.append(tn)
            pred_all.append(pn)
            cn0_all.append(sats.cn0[inside])
            el_all.append(sats.elevation[inside])
            margin_all.append(vp.margin[inside])
            per_heading[h].append((tn, pn))
            if h == HEADINGS[0]:
                st, sp = gnss.skyline(masks[i], cam), gnss.skyline(pred[i], cam)
                sky_err.append(np.abs(np.maximum(st.elevation, MIN_EL) - np.maximum(sp.elevation, MIN_EL)))
                sky_true.append(st.elevation)
    tn, pn = np.concatenate(truth_all), np.concatenate(pred_all)
    cn0, el, margin = np.concatenate(cn0_all), np.concatenate(el_all), np.concatenate(margin_all)
    agree, rec, prec = scores(tn, pn)
    err = np.concatenate(sky_err)
    high = np.concatenate(sky_true) >= MIN_EL
    lines = [
        "## GNSS line of sight (issue 18)",
        "",
        f"Generated by `python benches/evaluate_gnss.py` with chromaseg {chromaseg.__version__} on "
        f"{platform.machine()} ({time.perf_counter() - t_start:.0f} s). Satellites: the static RINEX 3.02 "
        f"files of taroz/ge-gnss-visibility (GPS, GLONASS, Galileo, BeiDou, QZSS; {n_epochs} epochs 30 s apart, "
        f"receiver {POSITION[0]}, {POSITION[1]}, {POSITION[2]} m), broadcast orbits by `satellites_from_nav`, "
        f"elevation >= {MIN_EL:g} deg: {len(sats)} satellite-epochs. Masks: the {len(imgs)} `fisheye_gnss` "
        "frames (926x926; research use only), equidistant camera from the lens ROI (180 deg), headings "
        f"{', '.join(f'{h:g}' for h in HEADINGS)} deg. Prediction: `SkyClassifier()` (defaults), "
        f"{FOLDS} contiguous-block cross-validation. Reference: the verdicts from the ground-truth mask. "
        "NLOS is the positive class.",
        "",
        "| verdicts | satellites | agreement | NLOS recall | NLOS precision | target |",
        "|---|---:|---:|---:|---:|---|",
        f"| predicted mask vs true mask | {tn.size} | {100 * agree:.2f} % | {100 * rec:.2f} % | "
        f"{100 * prec:.2f} % | agreement >= 97 %, recall >= 95 % |",
    ]
    for h in HEADINGS:
        a, r, p = scores(np.concatenate([x[0] for x in per_heading[h]]), np.concatenate([x[1] for x in per_heading[h]]))
        lines.append(f"| heading {h:g} deg | {sum(x[0].size for x in per_heading[h])} | {100 * a:.2f} % | "
                     f"{100 * r:.2f} % | {100 * p:.2f} % | |")
    hi = el >= 30
    a, r, p = scores(tn[hi], pn[hi])
    lines.append(f"| elevation >= 30 deg only | {int(hi.sum())} | {100 * a:.2f} % | {100 * r:.2f} % | "
                 f"{100 * p:.2f} % | |")
    for mm in (2.0, 5.0):
        sel = margin >= mm
        a, r, p = scores(tn[sel], pn[sel])
        lines.append(f"| predicted margin >= {mm:g} deg ({100 * sel.mean():.0f} % of them) | {int(sel.sum())} | "
                     f"{100 * a:.2f} % | {100 * r:.2f} % | {100 * p:.2f} % | |")
    lines += [
        "",
        "The margin (angle to the nearest sky boundary of the *predicted* mask) tells which verdicts to "
        "trust: the disagreements sit near the boundaries.",
        "",
        f"True-mask NLOS share: {100 * tn.mean():.1f} % of the satellites.",
        "",
        "| skyline (heading 0, 360 azimuths x 45 frames, elevations clipped below at 10 deg) | median | "
        "90th percentile | mean | target |",
        "|---|---:|---:|---:|---|",
        f"| abs(predicted - true), degrees | {np.median(err):.2f} | {np.percentile(err, 90):.2f} | "
        f"{err.mean():.2f} | median <= 2 deg |",
        f"| the same on the azimuths whose true skyline is >= 10 deg ({100 * high.mean():.0f} %) | "
        f"{np.median(err[high]):.2f} | {np.percentile(err[high], 90):.2f} | {err[high].mean():.2f} | |",
        "",
        f"Both skylines are read on the same 0.5 deg polar grid, so they are equal (error 0) wherever the "
        f"masks agree along the ray: {100 * (err == 0).mean():.0f} % of the azimuths.",
        "",
        "### C/N0-threshold baseline (for reference)",
        "",
        "The classic single-antenna rule calls a satellite NLOS when its C/N0 is below a threshold. The "
        "observation file's C/N0 (S1C, BeiDou S1I) was recorded in Tokyo, under a sky unrelated to these "
        "masks, so against the mask verdicts it can only show the level such a rule reaches without "
        "seeing the sky (it does not apply to these frames physically):",
        "",
        "| C/N0 threshold (dB-Hz) | satellites with C/N0 | called NLOS | agreement | NLOS recall | NLOS precision |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    has = cn0 > 0
    for thr in (30.0, 35.0, 40.0):
        cn_nlos = cn0[has] < thr
        a, r, p = scores(tn[has], cn_nlos)
        lines.append(f"| {thr:g} | {int(has.sum())} | {100 * cn_nlos.mean():.1f} % | {100 * a:.2f} % | "
                     f"{100 * r:.2f} % | {100 * p:.2f} % |")
    ok = agree >= 0.97 and rec >= 0.95 and float(np.median(err)) <= 2.0
    lines += ["", f"Targets {'met' if ok else 'NOT all met'}: agreement {100 * agree:.2f} % (>= 97), NLOS recall "
              f"{100 * rec:.2f} % (>= 95), median skyline error {np.median(err):.2f} deg (<= 2)."]
    text = "\n".join(lines)
    print(text)
    write_section(args.markdown, "gnss", text)


if __name__ == "__main__":
    main()
