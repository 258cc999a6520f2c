"""The ``chromaseg`` command.

``chromaseg demo`` runs the instrument, fusion and sky pipelines (and the
colour kernels) on real photos and writes an HTML page of the results;
``chromaseg instrument`` segments surgical instruments in frames;
``chromaseg fuse`` restores saturated regions from a second exposure;
``chromaseg sky train | classify | evaluate`` learns, applies and scores a
sky / not-sky region classifier; ``chromaseg gnss`` classifies GNSS
satellites as line of sight or not from the sky mask of fisheye frames.

The pipeline commands read image files, globs, folders and videos
(``chromaseg[video]``), show a progress bar on a terminal, write results as
they go (PNG files and one JSON Lines row per frame in
``OUTPUT/results.jsonl``), continue an interrupted run with ``--resume``,
skip unreadable frames with ``--keep-going`` and run on a Dask cluster with
``--scheduler ADDRESS`` (``chromaseg[dask]``).

Exit status: 0 success; 1 an input or output error (one line on standard
error); 2 a usage error (a value out of range, an unknown option); 130
interrupted (Ctrl-C; ``--resume`` continues); 70 an unexpected internal
error (one line; set ``CHROMASEG_DEBUG=1`` for the traceback, and please
report it).
"""

from __future__ import annotations

import argparse
import os
import sys

from .. import __version__, set_num_threads
from ..errors import ChromasegError
from . import _common, demo, pipelines
from ._common import UsageError, max_threads

__all__ = ["main", "build_parser", "max_threads"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``chromaseg`` (all subcommands)."""
    parser = argparse.ArgumentParser(prog="chromaseg", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"chromaseg {__version__}")
    parser.add_argument("--threads", type=_common.threads_arg, default=None,
                        help=f"worker threads, 1..{max_threads()} (4 per core; default: one per core)")
    sub = parser.add_subparsers(dest="command", required=True)
    demo.add_parser(sub)
    pipelines.add_parsers(sub)
    from ..gnss import cli as gnss_cli  # numpy only; its per-frame work is gnss.cli.process_frame

    gnss_cli.add_parser(sub)
    return parser


def _one_line(e: BaseException) -> str:
    lines = [ln.strip() for ln in str(e).strip().splitlines() if ln.strip()]
    return "; ".join(lines) if lines else type(e).__name__


def main(argv: list[str] | None = None) -> int:
    """Run ``chromaseg`` with ``argv`` (default ``sys.argv[1:]``); the exit status."""
    args = build_parser().parse_args(argv)
    prog = " ".join(["chromaseg", args.command] + ([args.action] if getattr(args, "action", None) else []))
    try:
        if args.threads is not None:
            set_num_threads(args.threads)
        return int(args.func(args))
    except UsageError as e:
        print(f"{prog}: {_one_line(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except (ChromasegError, OSError) as e:
        msg = _one_line(e)
        if isinstance(e, OSError) and e.filename and str(e.filename) not in msg:
            msg = f"{e.filename}: {msg}"
        print(f"{prog}: {msg}", file=sys.stderr)
        return 1
    except Exception as e:  # a bug: still one line, and a distinct status
        if os.environ.get("CHROMASEG_DEBUG"):
            raise
        print(f"{prog}: internal error: {type(e).__name__}: {_one_line(e)} "
              "(please report it; CHROMASEG_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 70
