"""Running a per-frame function over a frame stream: :func:`run_batch`."""

from __future__ import annotations

import json
import os
import queue
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import bool_param, int_param
from ..errors import ChromasegError, InvalidDtypeError, InvalidInputError
from ._output import Progress, ResultLog, remove_stale_temporaries, write_png
from ._sources import BatchError, Frame, FrameRef, _decode_error, _one_line, _path_arg, is_video

@dataclass(frozen=True)
class FrameOutput:
    """What a per-frame function returns.

    Attributes
    ----------
    images : Mapping[str, ndarray]
        Images to write, by suffix: ``{"mask": m}`` is written as
        ``{key}_mask.png``.
    row : Mapping[str, Any]
        JSON-serialisable fields of the frame's row (``key`` and ``source``
        are added).
    message : str
        One line printed for the frame (empty: none).
    """

    images: Mapping[str, Any] = field(default_factory=dict)
    row: Mapping[str, Any] = field(default_factory=dict)
    message: str = ""


@dataclass(frozen=True)
class BatchSummary:
    """The outcome of :func:`run_batch`.

    Attributes
    ----------
    processed, skipped, failed : int
        Frames processed in this run, skipped as already done (resume), and
        failed (unreadable or rejected; with ``keep_going`` only).
    interrupted : bool
        Ctrl-C stopped the batch.
    seconds : float
        Wall time of the run.
    output : pathlib.Path
        The output folder.
    errors : tuple of str
        One line per failed frame.
    """

    processed: int
    skipped: int
    failed: int
    interrupted: bool
    seconds: float
    output: Path
    errors: tuple[str, ...] = ()

    @property
    def rate(self) -> float:
        """Processed frames per second (0 when none)."""
        return self.processed / self.seconds if self.seconds > 0 and self.processed else 0.0


#: ``mapper(process, frames)`` yields ``(frame, output_or_exception)`` in order.
Mapper = Callable[[Callable[[Frame], FrameOutput], Iterable[Frame]], Iterator[tuple[Frame, Any]]]

#: Exceptions of a per-frame function that mean "this frame is rejected"
#: (logged, then stop or skip): chromaseg's documented errors and OSError.
FRAME_ERRORS: tuple[type[BaseException], ...] = (ChromasegError, OSError)


def serial_mapper(process: Callable[[Frame], FrameOutput], frames: Iterable[Frame]) -> Iterator[tuple[Frame, Any]]:
    """Apply ``process`` to each readable frame in this process, in order.

    Frames with ``error`` set pass through unprocessed; a documented error
    raised by ``process`` (:data:`FRAME_ERRORS`) is returned in place of
    the output.
    """
    for frame in frames:
        if frame.error is not None:
            yield frame, None
            continue
        try:
            yield frame, process(frame)
        except FRAME_ERRORS as e:
            yield frame, e


class _Writer:
    """Writes frames' images then their rows, in order, in one background
    thread, at most ``depth`` frames behind."""

    def __init__(self, out: Path, log: ResultLog, depth: int = 2) -> None:
        self.out = out
        self.log = log
        self.q: queue.Queue[Any] = queue.Queue(maxsize=depth)
        self.error: BaseException | None = None
        self.t = threading.Thread(target=self._work, name="chromaseg-writer", daemon=True)
        self.t.start()

    def _work(self) -> None:
        while True:
            item = self.q.get()
            if item is None:
                return
            if self.error is not None:
                continue
            key, images, row = item
            try:
                for suffix, img in images.items():
                    write_png(self.out / f"{key}_{suffix}.png", img)
                self.log.append(row)
            except BaseException as e:
                self.error = e

    def put(self, key: str, images: Mapping[str, Any], row: Mapping[str, Any]) -> None:
        self.check()
        self.q.put((key, images, row))

    def check(self) -> None:
        if self.error is not None:
            raise self.error

    def close(self) -> None:
        self.q.put(None)
        self.t.join()


def _row(frame: Frame, out: FrameOutput | None, error: str | None) -> dict[str, Any]:
    row: dict[str, Any] = {"key": frame.key, "source": frame.ref.source}
    if is_video(frame.ref.source):
        row["frame"] = frame.ref.index
        if frame.ref.time is not None:
            row["time"] = round(frame.ref.time, 6)
    if error is not None:
        row["error"] = error
    elif out is not None:
        row.update(out.row)
    return row


def run_batch(
    frames: Iterable[Frame],
    process: Callable[[Frame], FrameOutput],
    output: str | os.PathLike[str],
    *,
    resume: bool = False,
    keep_going: bool = False,
    total: int | None = None,
    progress: Progress | bool | None = None,
    quiet: bool = True,
    mapper: Mapper | None = None,
    log_name: str = "results.jsonl",
    label: str = "",
) -> BatchSummary:
    """Run a per-frame function over a stream of frames, writing results as
    they go.

    Parameters
    ----------
    frames : iterable of Frame
        Typically :func:`iter_frames`. When ``resume`` is set, pass
        ``skip=`` to it from :func:`resume_filter` so that done image files
        are not even decoded; frames already done are skipped here anyway.
    process : callable
        ``process(frame) -> FrameOutput``. Raise a chromaseg error (or
        OSError) to reject a frame.
    output : str or os.PathLike
        Output folder (created). Holds ``{key}_{suffix}.png`` files and the
        log ``log_name``.
    resume : bool, optional
        Skip frames whose row is in the log (see :class:`ResultLog`).
    keep_going : bool, optional
        Log unreadable or rejected frames as error rows and go on, instead
        of raising :class:`BatchError` at the first one.
    total : int, optional
        Frames expected, for the progress bar.
    progress : Progress or bool or None, optional
        A bar to update; None (default) draws one on a terminal; False none.
    quiet : bool, optional
        Do not print the frames' messages (default True).
    mapper : callable, optional
        ``mapper(process, frames)`` yielding ``(frame, output or exception
        or None)`` in order; default :func:`serial_mapper`. Use
        :func:`chromaseg.parallel.frame_mapper` for a Dask cluster.
    log_name : str, optional
        File name of the JSON Lines log.
    label : str, optional
        Text before the progress bar.

    Returns
    -------
    BatchSummary

    Raises
    ------
    BatchError
        An unreadable or rejected frame without ``keep_going``; an output
        or the log cannot be written (a full disk): one-line message. What
        was written before stays usable by ``resume``.
    InvalidInputError
        Bad arguments or inputs (from the frame source).

    Notes
    -----
    Ctrl-C (KeyboardInterrupt) is caught: the frame being written is either
    complete or absent, the log is flushed, and the summary has
    ``interrupted=True``.
    """
    output = _path_arg(output, "output")
    resume, keep_going, quiet = (bool_param(n, v) for n, v in (("resume", resume), ("keep_going", keep_going),
                                                                 ("quiet", quiet)))
    if not callable(process):
        raise InvalidDtypeError(f"process: expected a callable, got {type(process).__name__}")
    if mapper is not None and not callable(mapper):
        raise InvalidDtypeError(f"mapper: expected a callable or None, got {type(mapper).__name__}")
    if total is not None:
        total = int_param("total", total, 0)
    if progress is not None and not isinstance(progress, (bool, Progress)):
        raise InvalidDtypeError(f"progress: expected a Progress, a bool or None, got {type(progress).__name__}")
    _log_name(log_name)
    if not isinstance(label, str):
        raise InvalidDtypeError(f"label: expected a str, got {type(label).__name__}")
    if not isinstance(frames, Iterable) or isinstance(frames, (str, bytes, np.ndarray)):
        raise InvalidDtypeError(f"frames: expected an iterable of Frame, got {type(frames).__name__}")
    out = Path(output)
    if out.exists() and not out.is_dir():
        raise BatchError(f"{out}: the output exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BatchError(f"{out}: cannot create the output folder ({e.strerror or e})") from e
    remove_stale_temporaries(out)
    log = ResultLog(out / log_name, resume=resume)
    done = set(log.done) if resume else set()
    bar = progress if isinstance(progress, Progress) else Progress(
        total, enabled=False if progress is False else None, label=label)
    mapper = mapper or serial_mapper
    writer = _Writer(out, log)
    processed = skipped = failed = 0
    errors: list[str] = []
    interrupted = False
    t0 = time.perf_counter()

    def todo() -> Iterator[Frame]:
        nonlocal skipped
        for f in frames:
            if not isinstance(f, Frame):
                raise InvalidDtypeError(f"frames: expected Frame items (chromaseg.batch.iter_frames), got {type(f).__name__}")
            if f.error == "skipped" or f.key in done:
                skipped += 1
                bar.update()
                continue
            yield f

    try:
        try:
            for frame, result in mapper(process, todo()):
                error: str | None = None
                if frame.error is not None:
                    error = frame.error
                elif isinstance(result, BaseException):
                    error = _decode_error(frame.ref.source, result) if isinstance(result, OSError) \
                        else f"{frame.ref.source}: {_one_line(result)}"
                if error is not None:
                    failed += 1
                    errors.append(error)
                    writer.put(frame.key, {}, _row(frame, None, error))
                    if not keep_going:
                        writer.close()
                        writer.check()
                        raise BatchError(error)
                    bar.write(f"error (skipped): {error}", sys.stderr)
                    bar.update()
                    continue
                assert isinstance(result, FrameOutput)
                writer.put(frame.key, result.images, _row(frame, result, None))
                processed += 1
                if result.message and not quiet:
                    bar.write(result.message)
                bar.update()
        except KeyboardInterrupt:
            interrupted = True
        writer.close()
        writer.check()
    except OSError as e:
        raise BatchError(_decode_error(getattr(e, "filename", None) or str(out), e)) from e
    except KeyboardInterrupt:  # a second Ctrl-C while the writer drains
        interrupted = True
    finally:
        if writer.t.is_alive():
            writer.q.put(None)
        log.close()
        bar.close()
        close = getattr(frames, "close", None)
        if callable(close):  # stop the decoding thread of iter_frames now
            close()
    return BatchSummary(processed, skipped, failed, interrupted, time.perf_counter() - t0, out, tuple(errors))


def _log_name(name: Any) -> None:
    """The log's file name: a plain, non-empty name inside the output folder."""
    if not isinstance(name, str) or not name or os.sep in name or name in (".", ".."):
        raise InvalidInputError(f"log_name: expected a file name inside the output folder, got {name!r}")


def resume_filter(output: str | os.PathLike[str], *, log_name: str = "results.jsonl") -> Callable[[FrameRef], bool]:
    """``skip(ref)`` for :func:`iter_frames`: true for frames whose row
    (without error) is in ``output/log_name``.

    Examples
    --------
    >>> import os, tempfile
    >>> from chromaseg.batch import FrameRef, resume_filter
    >>> d = tempfile.mkdtemp()
    >>> with open(os.path.join(d, "results.jsonl"), "w") as log:
    ...     _ = log.write('{"key": "a"}\\n{"key": "b", "error": "x"}\\n{"ke')
    >>> f = resume_filter(d)
    >>> f(FrameRef("a.png", 0, "a")), f(FrameRef("b.png", 0, "b"))
    (True, False)
    """
    output = _path_arg(output, "output")
    _log_name(log_name)
    path = Path(output) / log_name
    done: set[str] = set()
    if path.exists():
        try:
            lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
        except OSError:
            lines = []
        for line in lines:
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict) and isinstance(row.get("key"), str) and "error" not in row:
                done.add(row["key"])
    return lambda ref: ref.key in done

