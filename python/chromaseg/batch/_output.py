"""Writing for :mod:`chromaseg.batch`: atomic files, the JSON Lines log,
the progress bar."""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import sys
import threading
import time
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from .. import io
from .._validate import bool_param, int_param
from ..errors import InvalidDtypeError
from ._sources import BatchError, _one_line, _path_arg

# --------------------------------------------------------------------------- writing


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Write a file under a temporary name in the same folder, then rename
    it into place (``os.replace``, atomic on POSIX and Windows).

    On any exception (a full disk, Ctrl-C) the temporary file is removed and
    the exception propagates: ``path`` holds either its previous content or
    the complete new one, never a part.

    Parameters
    ----------
    path : str or os.PathLike
        The final name.

    Yields
    ------
    pathlib.Path
        The temporary name to write to (``.{name}.{pid}.tmp`` beside it;
        the name keeps the final suffix last so writers that look at it
        still do: ``.x.png.123.tmp.png``).

    Examples
    --------
    >>> import os, tempfile
    >>> from chromaseg.batch import atomic_write
    >>> p = os.path.join(tempfile.mkdtemp(), "a.txt")
    >>> with atomic_write(p) as tmp:
    ...     _ = tmp.write_text("done")
    >>> with open(p) as f:
    ...     f.read(), os.listdir(os.path.dirname(p))
    ('done', ['a.txt'])
    """
    path = _path_arg(path, "path")
    final = Path(path)
    tmp = final.with_name(f".{final.name}.{os.getpid()}.{threading.get_ident() % 100000}.tmp{final.suffix}")
    try:
        yield tmp
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


_TEMPORARY = re.compile(r"^\..+\.\d+\.\d+\.tmp(\.[^.]*)?$")


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> int:
    """Delete the temporary files :func:`atomic_write` left in ``folder``
    when a process was killed (SIGKILL, power loss) before renaming them;
    the number deleted. Names that do not match its pattern are kept.
    """
    folder = _path_arg(folder, "folder")
    n = 0
    for q in Path(folder).iterdir():
        if _TEMPORARY.match(q.name) and q.is_file():
            with contextlib.suppress(OSError):
                q.unlink()
                n += 1
    return n


def write_png(path: str | os.PathLike[str], image: Any) -> None:
    """Write ``image`` as PNG with :func:`chromaseg.io.imwrite`, atomically
    (see :func:`atomic_write`).

    Raises
    ------
    OSError
        The file cannot be written (its ``filename`` is ``path``, not the
        temporary name); nothing is left under either name.
    """
    path = _path_arg(path, "path")
    try:
        with atomic_write(path) as tmp:
            io.imwrite(tmp, image)
    except OSError as e:
        raise OSError(e.errno, e.strerror or _one_line(e), os.fspath(path)) from e


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write UTF-8 text atomically (see :func:`atomic_write`)."""
    path = _path_arg(path, "path")
    if not isinstance(text, str):
        raise InvalidDtypeError(f"text: expected a str, got {type(text).__name__}")
    with atomic_write(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())


class ResultLog:
    """A JSON Lines file with one row per frame, appended as frames finish.

    Rows are objects with at least ``"key"``; a row with ``"error"`` records
    a frame that failed (it is not *done*: a resume retries it).

    Parameters
    ----------
    path : str or os.PathLike
        The log; created if absent.
    resume : bool, optional
        Keep the existing rows (and load the keys done) instead of starting
        a new log. Without it an existing log is replaced.

    Attributes
    ----------
    done : set of str
        Keys of the frames whose row (without error) is in the log.

    Raises
    ------
    BatchError
        The log cannot be read or written.
    """

    def __init__(self, path: str | os.PathLike[str], *, resume: bool = False) -> None:
        path = _path_arg(path, "path")
        resume = bool_param("resume", resume)
        self.path = Path(path)
        self.done: set[str] = set()
        valid: list[str] = []
        if resume and self.path.exists():
            try:
                text = self.path.read_bytes().decode("utf-8", errors="replace")
            except OSError as e:
                raise BatchError(f"{self.path}: cannot read the log to resume ({e.strerror or e})") from e
            for line in text.splitlines():
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue  # a line cut by a crash
                if isinstance(row, dict) and isinstance(row.get("key"), str):
                    valid.append(line)
                    if "error" not in row:
                        self.done.add(row["key"])
        try:
            # Rewritten through a temporary file so a cut line is dropped.
            write_text(self.path, "".join(v + "\n" for v in valid))
            self._f: IO[str] = open(self.path, "a", encoding="utf-8")
        except OSError as e:
            raise BatchError(f"{self.path}: cannot write the log ({e.strerror or e})") from e

    def append(self, row: Mapping[str, Any]) -> None:
        """Append one row (one ``write`` of one line, then flush)."""
        line = json.dumps(row, allow_nan=False, default=_json_default) + "\n"
        self._f.write(line)
        self._f.flush()
        if "error" not in row:
            self.done.add(str(row["key"]))

    def close(self) -> None:
        """Flush to disk and close."""
        if not self._f.closed:
            with contextlib.suppress(OSError):
                self._f.flush()
                os.fsync(self._f.fileno())
            self._f.close()


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (Path, tuple)):
        return str(o) if isinstance(o, Path) else list(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


# --------------------------------------------------------------------------- progress


class Progress:
    """A one-line progress bar with rate and ETA, drawn on a terminal only.

    Parameters
    ----------
    total : int or None
        Frames expected (None: unknown, no percentage or ETA).
    stream : file, optional
        Where to draw (default ``sys.stderr``).
    enabled : bool or None, optional
        Force on / off; None (default) draws only when ``stream`` is a TTY.
    label : str, optional
        Text before the bar.

    Notes
    -----
    The rate is frames per second over the frames done in this run; the ETA
    is ``(total - done) / rate``. Redrawn at most 10 times a second.
    """

    def __init__(self, total: int | None, *, stream: IO[str] | None = None, enabled: bool | None = None,
                 label: str = "") -> None:
        if total is not None:
            total = int_param("total", total, 0)
        if enabled is not None:
            enabled = bool_param("enabled", enabled)
        if not isinstance(label, str):
            raise InvalidDtypeError(f"label: expected a str, got {type(label).__name__}")
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(isatty and isatty()) if enabled is None else bool(enabled)
        self.total = total
        self.label = label
        self.done = 0
        self.t0 = time.perf_counter()
        self._last = 0.0
        self._drawn = False

    def text(self) -> str:
        """The bar's current text (also when not drawn)."""
        dt = time.perf_counter() - self.t0
        rate = self.done / dt if dt > 0 else 0.0
        head = f"{self.label}: " if self.label else ""
        if self.total:
            frac = min(self.done / self.total, 1.0)
            width = 24
            full = int(frac * width)
            bar = "#" * full + "-" * (width - full)
            eta = (self.total - self.done) / rate if rate > 0 else math.inf
            eta_s = "--:--" if not math.isfinite(eta) else f"{int(eta) // 60:02d}:{int(eta) % 60:02d}"
            return f"{head}[{bar}] {self.done}/{self.total} {100 * frac:3.0f}% {rate:.1f} frames/s ETA {eta_s}"
        return f"{head}{self.done} frames {rate:.1f} frames/s"

    def update(self, n: int = 1) -> None:
        """Count ``n`` more frames and redraw (rate-limited)."""
        self.done += n
        now = time.perf_counter()
        if self.enabled and (now - self._last > 0.1 or (self.total is not None and self.done >= self.total)):
            self._last = now
            self._draw()

    def _draw(self) -> None:
        cols = shutil.get_terminal_size((80, 20)).columns
        self.stream.write("\r" + self.text()[: cols - 1].ljust(cols - 1))
        self.stream.flush()
        self._drawn = True

    def write(self, line: str, stream: IO[str] | None = None) -> None:
        """Print a line above the bar."""
        out = stream if stream is not None else sys.stdout
        if self._drawn:
            cols = shutil.get_terminal_size((80, 20)).columns
            self.stream.write("\r" + " " * (cols - 1) + "\r")
            self.stream.flush()
        out.write(line + "\n")
        out.flush()
        if self._drawn:
            self._draw()

    def close(self) -> None:
        """End the bar's line."""
        if self.enabled and self._drawn:
            self._draw()
            self.stream.write("\n")
            self.stream.flush()


# --------------------------------------------------------------------------- running
