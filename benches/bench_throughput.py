"""Throughput of the three pipelines: frames per second serial, with the
native threads, through the batch layer, and on a two-process Dask
LocalCluster; the batch layer's overhead; the cluster's per-task overhead.

Frames are 640 x 480 RGB, made from the photos scikit-image ships (the
demo's inputs, ``chromaseg.cli.demo``, resampled to 640 x 480 and shifted
by a few pixels per frame so that no two frames are equal):

* instrument: retina.jpg with the painted grey shaft, ``instrument.segment``
  plus the overlay (``InstrumentStep``, what ``chromaseg instrument`` runs);
* fusion: the astronaut pair 2 EV apart, ``ExposureFuser.process``
  (``FuseStep``, ``--skip-below 0``: every frame is fused);
* sky: rocket.jpg, a model learnt on its left half (the demo's settings),
  ``SkyClassifier.predict`` (``SkyStep``).

Configurations (each the best of ``--repeats`` runs over ``--frames``
frames, interleaved: on a shared machine other processes only add time):

* ``compute, 1 thread``: the per-frame step on frames in memory,
  ``chromaseg.set_num_threads(1)`` — the per-frame cost *c*;
* ``compute, 2 threads``: the same with the native pool at 2 threads;
* ``batch, 1 / 2 threads``: ``chromaseg.batch.run_batch`` on PNG files:
  decoding (one frame ahead), the step, PNG writing (a background thread),
  the JSON Lines log — what the command line does; its overhead is
  ``batch / compute - 1``;
* ``LocalCluster 2 x 1``: ``run_batch`` with ``parallel.frame_mapper`` on a
  ``distributed.LocalCluster`` of two worker processes with one thread each,
  the workers reading the files, the results written here.

Usage::

    python benches/bench_throughput.py [--frames 40] [--repeats 3] [--markdown docs/benchmarks.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import chromaseg
from chromaseg import batch, exposure, instrument, io, parallel, sky
from chromaseg.batch import Frame, FrameRef
from chromaseg.cli import demo
from chromaseg.cli.pipelines import FuseStep, InstrumentStep, SkyStep

sys.path.insert(0, str(Path(__file__).resolve().parent))
from docsection import write_section  # noqa: E402

H, W = 480, 640


def _resample(img: np.ndarray) -> np.ndarray:
    """Nearest-neighbour resampling to 480 x 640."""
    r = np.minimum((np.arange(H) + 0.5) * img.shape[0] / H, img.shape[0] - 1).astype(int)
    c = np.minimum((np.arange(W) + 0.5) * img.shape[1] / W, img.shape[1] - 1).astype(int)
    return np.ascontiguousarray(img[r][:, c])


def _shifted(img: np.ndarray, i: int) -> np.ndarray:
    return np.ascontiguousarray(np.roll(img, (i % 7) - 3, axis=1))


def workloads(n: int) -> dict[str, tuple[Callable[[Frame], Any], list[tuple[np.ndarray, ...]]]]:
    ins, _, _ = demo.sample_instrument()
    ins = _resample(ins)
    prim, sec, _ = demo.sample_pair()
    prim, sec = _resample(prim), _resample(sec)
    rk, rule, _ = demo.sample_sky()
    rk, rule = _resample(rk), _resample(rule)
    clf = sky.SkyClassifier(**demo.SKY_DEMO_SETTINGS)
    clf.fit([rk[:, : W // 2]], [rule[:, : W // 2]])
    return {
        "instrument": (InstrumentStep(instrument.DEFAULT), [(_shifted(ins, i),) for i in range(n)]),
        "fusion": (FuseStep(exposure.DEFAULT, 0.0, False), [(_shifted(prim, i), _shifted(sec, i)) for i in range(n)]),
        "sky": (SkyStep(clf, None, None), [(_shifted(rk, i),) for i in range(n)]),
    }


def _frames(images: list[tuple[np.ndarray, ...]]) -> list[Frame]:
    return [Frame(FrameRef(f"f{i:04d}.png", 0, f"f{i:04d}"), ims) for i, ims in enumerate(images)]


def time_compute(step: Callable[[Frame], Any], frames: list[Frame]) -> float:
    step(frames[0])  # warm
    t0 = time.perf_counter()
    for f in frames:
        step(f)
    return time.perf_counter() - t0


class SleepStep:
    """Returns the real step's outputs after sleeping for its compute time:
    the batch layer's own cost with the CPU left free (``time.sleep``
    releases the interpreter and uses no core)."""

    def __init__(self, outputs: dict[int, Any], seconds: float) -> None:
        self.outputs, self.seconds = outputs, seconds

    def __call__(self, frame: Frame) -> Any:
        time.sleep(self.seconds)
        return self.outputs[int(frame.key[-4:])]  # f0012 / p0012: frame 12


def write_inputs(images: list[tuple[np.ndarray, ...]], root: Path) -> list[list[Path]]:
    """One folder per image of the tuple (primary / secondary)."""
    folders: list[list[Path]] = []
    for k in range(len(images[0])):
        d = root / f"in{k}"
        d.mkdir(parents=True)
        paths = []
        for i, ims in enumerate(images):
            paths.append(d / f"{'ps'[k] if len(images[0]) > 1 else 'f'}{i:04d}.png")
            io.imwrite(paths[-1], ims[k])
        folders.append(paths)
    return folders


def time_batch(step: Callable[[Frame], Any], folders: list[list[Path]], out: Path, *,
               mapper: Any = None, decode_here: bool = True) -> float:
    if len(folders) == 1:
        stream = batch.iter_frames(folders[0], decode_images=decode_here)
    else:
        stream = batch.zip_frames(*(batch.iter_frames(p) for p in folders))
    t0 = time.perf_counter()
    s = batch.run_batch(stream, step, out, progress=False, mapper=mapper)
    dt = time.perf_counter() - t0
    assert s.processed == len(folders[0]) and s.failed == 0, s
    return dt


def cluster_overhead(client: Any, n: int = 200) -> tuple[float, float]:
    """(setup seconds of the first call, seconds per task) for a trivial task."""
    small = [np.zeros(4, np.uint8) for _ in range(n)]
    t0 = time.perf_counter()
    list(parallel.map_frames(np.sum, small[:1], client=client))
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    list(parallel.map_frames(np.sum, small, client=client))
    return setup, (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--markdown", help="write the 'throughput' section of this Markdown file")
    args = ap.parse_args()
    import distributed

    n = args.frames
    load0 = _loadavg()
    loads = workloads(n)
    results: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=":0") as cluster, distributed.Client(cluster) as client:
            setup, per_task = cluster_overhead(client)
            for name, (step, images) in loads.items():
                frames = _frames(images)
                folders = write_inputs(images, root / name)
                r: dict[str, list[float]] = {}
                for rep in range(args.repeats):
                    for threads in (1, 2):
                        chromaseg.set_num_threads(threads)
                        r.setdefault(f"compute{threads}", []).append(time_compute(step, frames))
                        r.setdefault(f"batch{threads}", []).append(
                            time_batch(step, folders, root / name / f"out{threads}_{rep}"))
                    chromaseg.set_num_threads(1)
                    mapper = parallel.frame_mapper(client, threads=1)
                    r.setdefault("cluster", []).append(
                        time_batch(step, folders, root / name / f"outc_{rep}", mapper=mapper,
                                   decode_here=len(folders) > 1))
                chromaseg.set_num_threads(1)
                c1 = min(r["compute1"]) / n
                sleeper = SleepStep({i: step(f) for i, f in enumerate(frames)}, c1)
                for rep in range(args.repeats):
                    r.setdefault("sleep", []).append(time_batch(sleeper, folders, root / name / f"outs_{rep}"))
                chromaseg.set_num_threads(None)
                # The best of the runs: on a shared machine the other processes only ever add time.
                results[name] = {k: min(v) / n for k, v in r.items()}
                med = results[name]
                print(f"{name}: " + ", ".join(f"{k} {1e3 * v:.1f} ms/frame" for k, v in med.items()), flush=True)
    text = markdown(results, n, args.repeats, setup, per_task, (load0, _loadavg()))
    print(text)
    if args.markdown:
        write_section(args.markdown, "throughput", text)


def _loadavg() -> str:
    try:
        return Path("/proc/loadavg").read_text().split()[0]
    except OSError:
        return "?"


def markdown(results: dict[str, dict[str, float]], n: int, repeats: int, setup: float, per_task: float,
             load: tuple[str, str] = ("?", "?")) -> str:
    cpu = platform.processor() or platform.machine()
    lines = [
        "<!-- generated by benches/bench_throughput.py; do not edit by hand -->",
        "## Throughput: frames per second per pipeline, the batch layer and a two-process cluster",
        "",
        f"`python benches/bench_throughput.py --frames {n} --repeats {repeats} --markdown docs/benchmarks.md` "
        f"on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {os.cpu_count()} cores ({cpu}), "
        f"chromaseg {chromaseg.__version__}, Python {platform.python_version()}. 640 x 480 frames made from "
        "scikit-image's photos (the demo's inputs); the best of the runs (interleaved), per frame. One-minute load average "
        f"{load[0]} at the start and {load[1]} at the end (the machine is shared: with other processes on the "
        "cores, the background threads of the batch layer cannot overlap with compute, and its overhead is "
        "then the plain sum of decoding and encoding).",
        "",
        "| pipeline | compute, 1 thread | compute, 2 threads | batch, 1 thread | batch, 2 threads "
        "| LocalCluster 2 x 1 | batch overhead, 1 thread | batch overhead, 2 threads | layer latency, CPU free |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]

    def fps(s: float) -> str:
        return f"{1 / s:.1f} fps ({1e3 * s:.1f} ms)"

    for name, r in results.items():
        o1 = r["batch1"] / r["compute1"] - 1
        o2 = r["batch2"] / r["compute2"] - 1
        o3 = r["sleep"] / r["compute1"] - 1
        lines.append(f"| {name} | {fps(r['compute1'])} | {fps(r['compute2'])} | {fps(r['batch1'])} | "
                     f"{fps(r['batch2'])} | {fps(r['cluster'])} | {100 * o1:+.1f} % | {100 * o2:+.1f} % | "
                     f"{100 * o3:+.1f} % |")
    lines += [
        "",
        "*compute* is the per-frame step on frames in memory (segment + overlay, fuse, predict); *batch* is "
        "`chromaseg.batch.run_batch` on PNG files: decoding one frame ahead in a thread, the step, PNG writing in "
        "a background thread, one JSON Lines row per frame (what the command line runs, without the progress bar "
        "which is drawn only on a terminal); the overhead is batch / compute - 1. The LocalCluster column is "
        "`run_batch` with `chromaseg.parallel.frame_mapper`: two worker processes of one thread, the workers "
        "decoding the files (fusion's pairs are decoded here and sent), the results written here. *Layer latency, "
        "CPU free* runs the same batch with a step that sleeps for the compute time and returns the real outputs: "
        "what the layer adds when a core is free for its reading and writing threads (the design's own cost; "
        "the 5 % target of issue 14). When no core is free — the pipeline on all cores, or other processes on "
        "the machine — decoding and encoding (about 3 ms and 2-4 ms per 640 x 480 frame) add to the compute.",
        "",
        f"Cluster overhead measured here: first call (plugin, scatter) {1e3 * setup:.0f} ms; "
        f"{1e3 * per_task:.2f} ms per task for a trivial task (scheduling and the round trip).",
        "",
        "### The scaling model",
        "",
        "With per-frame compute *c* (one thread; the *compute, 1 thread* column), a per-frame overhead *o* "
        "(scheduling and round trip, the figure above, plus the frame's bytes over the network when the client "
        "sends it: 0.9 MB for 640 x 480 RGB, ~8 ms at 1 Gbit/s, nothing when workers read shared files), "
        "a one-time setup *s* (the model scattered once per worker, the thread plugin) and *W* workers with "
        "native speed-up *eta* on their threads, F frames take",
        "",
        "    t(F) = s + F (c / eta + o) / W",
        "",
        "and the client is the ceiling: it writes the results (PNG encoding, ~5-10 ms per 640 x 480 frame on one "
        "core) and, for videos and pairs, decodes and ships the frames, so throughput stops growing at about "
        "1 / (write + decode + send) frames per second per client core; beyond that, split the inputs over several "
        "`chromaseg` invocations (one per video or folder) against the same scheduler. On this 2-core machine "
        "the two worker processes and the client share the cores, so the cluster cannot beat the native threads; "
        "on a cluster each worker brings its own cores and W scales the compute term.",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
