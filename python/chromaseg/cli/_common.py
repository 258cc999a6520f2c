"""What every chromaseg command shares: the error contract, the thread
bound, ``--set`` overrides, the batch options and how a batch is run."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import batch, io
from ..batch import BatchSummary, Frame, FrameOutput
from ..errors import ChromasegError, InvalidInputError


def max_threads() -> int:
    """The largest ``--threads`` accepted: 4 per logical core (at least 4),
    at most 1024 (the bound of :func:`chromaseg.set_num_threads`)."""
    return min(1024, max(4, 4 * (os.cpu_count() or 1)))


class UsageError(ChromasegError, ValueError):
    """A command-line value is out of its documented range (exit status 2)."""


def threads_arg(text: str) -> int:
    """argparse type of ``--threads``: an int in 1..max_threads()."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not 1 <= n <= max_threads():
        raise argparse.ArgumentTypeError(f"expected 1..{max_threads()} (4 per core), got {n}")
    return n


def fraction_arg(text: str) -> float:
    """argparse type of a fraction in [0, 1] (finite)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}") from None
    if not 0.0 <= v <= 1.0:  # also rejects NaN
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text}")
    return v


def overrides(items: Sequence[str] | None, allowed: Sequence[str] | None = None) -> dict[str, Any]:
    """Parse repeated ``--set NAME=VALUE`` (VALUE as JSON, else a string).

    Raises
    ------
    UsageError
        Not NAME=VALUE, or NAME not in ``allowed``.
    """
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not key or not sep:
            raise UsageError(f"--set expects NAME=VALUE, got {item!r}")
        if allowed is not None and key not in allowed:
            raise UsageError(f"--set {key}: unknown setting; expected one of {', '.join(sorted(allowed))}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def read_image(path: str | os.PathLike[str], *, mode: io.Mode = "rgb") -> np.ndarray:
    """``io.imread`` with its default decoding limits; a missing, unreadable
    or corrupt file becomes a one-line error.

    Raises
    ------
    InvalidInputError
        The file cannot be read or decoded (message names it).
    """
    p = os.fspath(path)
    try:
        return io.imread(p, mode=mode)
    except ChromasegError as e:
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise InvalidInputError(msg if p in msg else f"{p}: {msg}") from e
    except OSError as e:
        raise InvalidInputError(batch._decode_error(p, e)) from e


def to_u8(x: np.ndarray, lo: float | None = None, hi: float | None = None) -> np.ndarray:
    """Scale a real image linearly to uint8 for display (constant: zeros)."""
    lo = float(x.min()) if lo is None else lo
    hi = float(x.max()) if hi is None else hi
    scaled = (x.astype(np.float64) - lo) / (hi - lo) if hi > lo else np.zeros(x.shape)
    return np.floor(np.clip(scaled, 0, 1) * 255 + 0.5).astype(np.uint8)


def add_batch_options(p: argparse.ArgumentParser, default_output: str) -> None:
    """The options of every pipeline command."""
    p.add_argument("--output", default=default_output, help=f"output folder (default: ./{default_output})")
    p.add_argument("--resume", action="store_true",
                   help="skip frames already in OUTPUT/results.jsonl (continue an interrupted batch)")
    p.add_argument("--keep-going", action="store_true",
                   help="log unreadable or rejected frames and go on (default: stop at the first, exit 1)")
    p.add_argument("--recursive", action="store_true", help="also read the sub-folders of input folders")
    p.add_argument("--quiet", action="store_true", help="no line per frame (the summary and errors only)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (drawn only on a terminal anyway)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the frames on this Dask scheduler (tcp://host:8786 or a scheduler .json file; "
                        "needs chromaseg[dask])")


def inputs(items: Sequence[str], recursive: bool, output: str | None = None) -> list[Path]:
    """Expand the command's inputs (files, globs, folders, videos), less
    anything inside the output folder (a rerun must not read its results)."""
    paths = batch.expand_inputs(items, recursive=recursive)
    if output is None:
        return paths
    out = Path(output).resolve()
    kept = [p for p in paths if out not in p.resolve().parents]
    if not kept:
        raise InvalidInputError(f"inputs: every input is inside the output folder {output}")
    return kept


def frames(paths: Sequence[Path], args: argparse.Namespace, *, decode_here: bool = True) -> Iterator[Frame]:
    """The frame stream of ``paths``, skipping done frames with --resume."""
    skip = batch.resume_filter(args.output) if args.resume else None
    return batch.iter_frames(paths, skip=skip, decode_images=decode_here)


def total(paths: Sequence[Path]) -> int | None:
    """Frames expected, from the headers (None: a video declares no count)."""
    return batch.count_frames(paths)


def run(prog: str, args: argparse.Namespace, stream: Iterator[Frame], process: Callable[[Frame], FrameOutput],
        n: int | None, *, parallel_ok: bool = True) -> int:
    """Run a batch, print its summary; the exit status."""
    mapper = None
    client = None
    if args.scheduler:
        if not parallel_ok:
            raise UsageError("--scheduler: this command's frames depend on each other (--track); run it without")
        from .. import parallel

        client = parallel.connect(args.scheduler)
        mapper = parallel.frame_mapper(client, threads=args.threads)
    try:
        summary = batch.run_batch(stream, process, args.output, resume=args.resume, keep_going=args.keep_going,
                                  total=n, progress=False if args.no_progress else None, quiet=args.quiet,
                                  mapper=mapper, label=prog)
    finally:
        if client is not None:
            client.close()
    if not summary.interrupted:
        _legacy_json(summary.output)
    print(summary_line(summary))
    if summary.interrupted:
        print(f"{prog}: interrupted; run the same command with --resume to continue", file=sys.stderr)
        return 130
    return 0


def log_rows(out: str | os.PathLike[str]) -> Iterator[dict[str, Any]]:
    """The rows of ``OUT/results.jsonl`` without error rows (a line cut by
    a crash is skipped)."""
    with open(Path(out) / "results.jsonl", encoding="utf-8") as f:
        for line in f:
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict) and "error" not in row:
                yield row


def _legacy_json(out: Path) -> None:
    """``results.json``: the log's rows (without error rows) as one JSON
    array, as the commands wrote before the log existed (kept for
    scripts that read it; deprecated, read ``results.jsonl``)."""
    write_json(out / "results.json", list(log_rows(out)))


def summary_line(s: BatchSummary) -> str:
    """One line: counts, time, rate and where the results are."""
    parts = [f"{s.processed} frame(s) processed"]
    if s.skipped:
        parts.append(f"{s.skipped} already done")
    if s.failed:
        parts.append(f"{s.failed} failed")
    return (", ".join(parts) + f" in {s.seconds:.2f} s ({s.rate:.1f} frames/s); "
            f"results in {s.output / 'results.jsonl'}")


def write_json(path: str | os.PathLike[str], obj: Any) -> None:
    """Write JSON atomically; an unwritable path is a one-line error."""
    p = Path(path)
    if p.is_dir():
        raise InvalidInputError(f"{p}: is a folder, expected a file name")
    try:
        batch.write_text(p, json.dumps(obj, indent=1, allow_nan=False))
    except OSError as e:
        raise InvalidInputError(batch._decode_error(str(p), e)) from e
