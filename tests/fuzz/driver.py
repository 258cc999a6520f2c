"""chromaseg's fuzz driver: random and degenerate inputs for every public
function, mutated PNG / JPEG / TIFF / npz files and CLI invocations.

Cases run in worker subprocesses with a memory cap (the worker's address
space after import plus ``--memory-mb``, default 1024) and a time limit per
case (``--case-seconds``, default 20). A case that kills its worker, hangs
or exhausts the cap is recorded and the worker restarted after it, so one bad
case never hides the rest. Every outcome is classified:

* ``result`` — the call returned (float results are checked for NaN / inf);
* ``documented`` — a documented exception: a ``chromaseg.ChromasegError``
  subclass, ``OSError`` from the file readers, or the CLI's one-line message
  with a non-zero exit;
* ``BAD`` — anything else: a crash (signal), a hang, ``MemoryError`` or the
  cap, ``InternalError`` (a caught Rust panic), any other exception type, NaN
  / inf in a result, a CLI traceback.

Usage::

    python tests/fuzz/driver.py --cases 4000 --workers 2           # bounded (CI)
    CHROMASEG_FUZZ_CASES=120000 python tests/fuzz/driver.py --markdown docs/robustness.md
    python tests/fuzz/driver.py --replay api:1234                  # one case, in process

Exit status 1 when any BAD outcome was seen. Cases are numbered; case ``i``
belongs to category ``CATEGORIES[i % 4]`` with seed ``i // 4 + --seed``, so a
run is reproducible.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import queue
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

CATEGORIES = ["api", "methods", "files", "cli"]
HERE = Path(__file__).resolve().parent


def _classify_value(v: object) -> str | None:
    """A reason why a returned value breaks the promises, or None."""
    import numpy as np

    seen = 0

    def walk(x: object, depth: int = 0) -> str | None:
        nonlocal seen
        seen += 1
        if depth > 4 or seen > 200:
            return None
        if isinstance(x, np.ndarray):
            if x.dtype.kind in "fc" and x.size and not np.isfinite(x).all():
                return f"non-finite values in a {x.dtype} result of shape {x.shape}"
            return None
        if isinstance(x, float) and not np.isfinite(x):
            return f"non-finite float result {x!r}"
        if isinstance(x, (list, tuple)):
            for y in x:
                r = walk(y, depth + 1)
                if r:
                    return r
        elif hasattr(x, "__dataclass_fields__"):
            for k in x.__dataclass_fields__:
                r = walk(getattr(x, k, None), depth + 1)
                if r:
                    return f"{k}: {r}"
        return None

    return walk(v)


_announce = lambda desc: None  # noqa: E731 - replaced in workers


def _run_case(category: str, seed: int, tmp: str) -> tuple[str, str, str]:
    """(outcome, description, detail) of one case, in this process."""
    import contextlib
    import io as pyio

    import chromaseg
    import cases

    if category == "cli":
        from chromaseg import cli

        desc, argv = cases.cli_case(seed, tmp)
        _announce("cli " + desc)
        err = pyio.StringIO()
        out = pyio.StringIO()
        code: object = 0
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
                code = cli.main(argv)
        except SystemExit as e:
            code = e.code
        except BaseException as e:  # noqa: BLE001 - every escape is a traceback
            return "BAD", "cli " + desc, f"traceback: {type(e).__name__}: {e}"
        text = err.getvalue()
        if "Traceback" in text:
            return "BAD", "cli " + desc, "traceback printed"
        if code in (0, None):
            return "result", "cli " + desc, ""
        lines = [ln for ln in text.strip().splitlines() if ln.strip()]
        if code == 2 and lines and lines[0].startswith("usage:"):
            return "documented", "cli " + desc, lines[-1][:200]  # argparse's usage error
        if not lines:
            return "BAD", "cli " + desc, f"exit {code} without a message"
        return "documented", "cli " + desc, lines[-1][:200]

    try:
        if category == "api":
            desc, call = cases.api_case(seed)
        elif category == "methods":
            desc, call = cases.method_case(seed)
        else:
            desc, call = cases.file_case(seed, tmp)
    except Exception as e:  # noqa: BLE001 - a case generator bug, not chromaseg's
        return "BAD", f"{category}:{seed} (generator)", f"case generator failed: {type(e).__name__}: {e}"
    _announce(desc)
    try:
        value = call()
    except chromaseg.InternalError as e:
        return "BAD", desc, f"InternalError: {e}"
    except chromaseg.ChromasegError as e:
        return "documented", desc, f"{type(e).__name__}: {str(e)[:160]}"
    except MemoryError as e:
        return "BAD", desc, f"MemoryError: {e}"
    except OSError as e:
        if category == "files" or desc.startswith(("io.", "batch.")):
            return "documented", desc, f"{type(e).__name__}: {str(e)[:160]}"
        return "BAD", desc, f"{type(e).__name__}: {e}"
    except Exception as e:  # noqa: BLE001 - the point of the exercise
        return "BAD", desc, f"{type(e).__name__}: {str(e)[:300]}"
    reason = _classify_value(value)
    if reason:
        return "BAD", desc, reason
    return "result", desc, ""


def worker_main(start: int, stop: int, base_seed: int, memory_mb: int) -> None:
    """Run cases start..stop, printing one JSON line before and after each."""
    import resource

    sys.path.insert(0, str(HERE))
    import numpy as np  # noqa: F401 - import before measuring the baseline

    import chromaseg  # noqa: F401
    import cases  # noqa: F401

    import atexit
    import shutil

    tmp = tempfile.mkdtemp(prefix="chromaseg-fuzz-")
    os.chdir(tmp)
    tempfile.tempdir = tmp  # the cases' own temporary folders go here too
    atexit.register(shutil.rmtree, tmp, True)
    with open("/proc/self/status") as fh:
        vm = next(int(ln.split()[1]) for ln in fh if ln.startswith("VmSize"))
    cap = (vm + memory_mb * 1024) * 1024
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    out = sys.__stdout__
    assert out is not None
    global _announce

    def announce(desc: str) -> None:
        print(json.dumps({"desc": desc[:300]}), file=out, flush=True)

    _announce = announce
    for i in range(start, stop):
        cat = CATEGORIES[i % len(CATEGORIES)]
        seed = base_seed + i // len(CATEGORIES)
        print(json.dumps({"start": i}), file=out, flush=True)
        outcome, desc, detail = _run_case(cat, seed, tmp)
        _clean(tmp)
        print(json.dumps({"end": i, "outcome": outcome, "desc": desc[:300], "detail": detail}), file=out, flush=True)


#: Fixtures the cases build once per worker and reuse.
_KEEP = {"good.npz", "in.png", "tiny.png", "bad.png", "big.png", "v.png"}


def _clean(tmp: str) -> None:
    """Delete what a case wrote (files, model copies, output folders), so a
    long run's disk use stays flat."""
    import shutil

    for name in os.listdir(tmp):
        if name in _KEEP:
            continue
        p = os.path.join(tmp, name)
        if os.path.isdir(p) and not os.path.islink(p):
            shutil.rmtree(p, ignore_errors=True)
        else:
            try:
                os.remove(p)
            except OSError:
                pass


class Pool:
    """Worker subprocesses pulling case ranges; restarts after a crash or hang."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.results: dict[int, dict[str, str]] = {}
        self.lock = threading.Lock()

    def _spawn(self, start: int, stop: int) -> subprocess.Popen[str]:
        env = dict(os.environ, MALLOC_ARENA_MAX="2", RUST_BACKTRACE="0", RAYON_NUM_THREADS=str(self.args.threads),
                   OPENBLAS_NUM_THREADS="1", PYTHONWARNINGS="ignore")
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(start), str(stop),
               "--seed", str(self.args.seed), "--memory-mb", str(self.args.memory_mb)]
        return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)

    def run_range(self, start: int, stop: int, deadline: float) -> None:
        i = start
        while i < stop and time.monotonic() < deadline:
            proc = self._spawn(i, stop)
            lines: queue.Queue[str | None] = queue.Queue()

            def pump() -> None:
                assert proc.stdout is not None
                for ln in proc.stdout:
                    lines.put(ln)
                lines.put(None)

            threading.Thread(target=pump, daemon=True).start()
            errbuf: list[str] = []
            threading.Thread(target=lambda: errbuf.extend(proc.stderr or []), daemon=True).start()
            current: int | None = None
            current_desc = "?"
            started = time.monotonic()
            while True:
                timeout = self.args.case_seconds if current is not None else 120.0
                try:
                    ln = lines.get(timeout=max(0.1, timeout - (time.monotonic() - started)))
                except queue.Empty:
                    proc.kill()
                    proc.wait()
                    if current is not None:
                        self._record(current, "BAD", current_desc, f"hang: no result after {self.args.case_seconds} s")
                        i = current + 1
                    else:
                        i = stop
                    break
                if ln is None:
                    code = proc.wait()
                    if current is not None:
                        tail = "".join(errbuf)[-300:].strip().replace("\n", " | ")
                        self._record(current, "BAD", current_desc, f"worker died (exit {code}): {tail}")
                        i = current + 1
                    else:
                        i = stop
                    break
                try:
                    msg = json.loads(ln)
                except ValueError:
                    continue
                if "desc" in msg and "end" not in msg:
                    current_desc = msg["desc"]
                    continue
                if "start" in msg:
                    current_desc = "?"
                    current = msg["start"]
                    started = time.monotonic()
                    if time.monotonic() > deadline:
                        proc.kill()
                        proc.wait()
                        i = stop
                        break
                else:
                    self._record(msg["end"], msg["outcome"], msg["desc"], msg["detail"])
                    current = None
                    started = time.monotonic()

    def _record(self, i: int, outcome: str, desc: str, detail: str) -> None:
        with self.lock:
            self.results[i] = {"outcome": outcome, "desc": desc, "detail": detail}


def summarise(results: dict[int, dict[str, str]]) -> tuple[dict[str, collections.Counter[str]], list[str]]:
    table: dict[str, collections.Counter[str]] = {c: collections.Counter() for c in CATEGORIES}
    bad = []
    for i, r in sorted(results.items()):
        cat = CATEGORIES[i % len(CATEGORIES)]
        table[cat][r["outcome"]] += 1
        if r["outcome"] == "BAD":
            bad.append(f"{cat}:{i // len(CATEGORIES)}  {r['desc']}  ->  {r['detail']}")
    return table, bad


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--worker", nargs=2, type=int, help=argparse.SUPPRESS)
    ap.add_argument("--cases", type=int, default=int(os.environ.get("CHROMASEG_FUZZ_CASES", "4000")))
    ap.add_argument("--seconds", type=float, default=float(os.environ.get("CHROMASEG_FUZZ_SECONDS", "600")),
                    help="stop starting new cases after this long")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--threads", type=int, default=1, help="chromaseg threads per worker")
    ap.add_argument("--seed", type=int, default=int(os.environ.get("CHROMASEG_FUZZ_SEED", "0")))
    ap.add_argument("--memory-mb", type=int, default=1024)
    ap.add_argument("--case-seconds", type=float, default=20.0)
    ap.add_argument("--replay", help="CATEGORY:SEED, run in this process and print the outcome")
    ap.add_argument("--markdown", help="write the summary into this file (section 'fuzz')")
    ap.add_argument("--json", help="write every BAD case and the counts here")
    args = ap.parse_args()
    if args.worker:
        worker_main(args.worker[0], args.worker[1], args.seed, args.memory_mb)
        return 0
    if args.replay:
        sys.path.insert(0, str(HERE))
        cat, seed = args.replay.split(":")
        print(_run_case(cat, int(seed), tempfile.mkdtemp()))
        return 0
    t0 = time.monotonic()
    deadline = t0 + args.seconds
    pool = Pool(args)
    n = args.cases
    bounds = [(n * k // args.workers, n * (k + 1) // args.workers) for k in range(args.workers)]
    threads = [threading.Thread(target=pool.run_range, args=(a, b, deadline)) for a, b in bounds]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    elapsed = time.monotonic() - t0
    table, bad = summarise(pool.results)
    total = sum(sum(c.values()) for c in table.values())
    print(f"fuzz: {total} cases in {elapsed:.0f} s ({args.workers} workers, seed {args.seed})")
    for cat, c in table.items():
        print(f"  {cat:8s} result {c['result']:6d}  documented {c['documented']:6d}  BAD {c['BAD']}")
    for b in bad[:50]:
        print("  BAD", b)
    if args.json:
        Path(args.json).write_text(json.dumps({"counts": {k: dict(v) for k, v in table.items()}, "bad": bad}, indent=1))
    if args.markdown:
        write_markdown(Path(args.markdown), table, bad, total, elapsed, args)
    print(f"{total - len(bad)} passed, {len(bad)} failed")
    return 1 if bad else 0


def write_markdown(path: Path, table: dict[str, collections.Counter[str]], bad: list[str], total: int,
                   elapsed: float, args: argparse.Namespace) -> None:
    import platform

    import chromaseg

    rows = ["| category | cases | result | documented error | BAD |", "|---|---:|---:|---:|---:|"]
    for cat, c in table.items():
        rows.append(f"| {cat} | {sum(c.values())} | {c['result']} | {c['documented']} | {c['BAD']} |")
    rows.append(f"| **all** | **{total}** | {sum(c['result'] for c in table.values())} | "
                f"{sum(c['documented'] for c in table.values())} | **{len(bad)}** |")
    body = "\n".join([
        f"Command: `CHROMASEG_FUZZ_CASES={args.cases} python tests/fuzz/driver.py --workers {args.workers} "
        f"--seed {args.seed} --markdown docs/robustness.md` — chromaseg {chromaseg.__version__}, "
        f"{platform.machine()}, {os.cpu_count()} cores, {elapsed:.0f} s, {args.memory_mb} MiB memory cap above the "
        f"worker's baseline, {args.case_seconds:.0f} s per case.",
        "",
        *rows,
        "",
        ("BAD cases:\n\n" + "\n".join(f"- `{b}`" for b in bad[:100])) if bad else "No BAD outcome.",
    ])
    sys.path.insert(0, str(HERE.parent.parent / "benches"))
    from docsection import write_section

    write_section(path, "fuzz", body)


if __name__ == "__main__":
    sys.exit(main())
