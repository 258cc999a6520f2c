"""Batches of frames that a person can run for hours.

The layer under every pipeline command of ``chromaseg`` (``instrument``,
``fuse``, ``sky classify``), usable from Python for any per-frame function:

1. **Sources** — :func:`expand_inputs` turns files, globs, folders and video
   files into an ordered list of paths; :func:`iter_frames` decodes them one
   frame ahead in a background thread (image decoding and PyAV's video
   decoding release the interpreter, so the next frame is read while the
   current one is processed). Videos need the ``video`` extra
   (``pip install 'chromaseg[video]'``, PyAV).
2. **Processing** — :func:`run_batch` applies a per-frame function
   ``process(frame) -> FrameOutput`` (or a *mapper* that applies it
   elsewhere, e.g. :func:`chromaseg.parallel.map_frames` on a Dask cluster).
3. **Results as they go** — each frame's PNG images are written by a
   background thread under a temporary name in the output folder and
   renamed into place (:func:`atomic_write`), then one JSON Lines row is
   appended to ``results.jsonl``. A file under its final name is therefore
   always complete, and a row is written only after its images.
4. **Resume, keep going, stop cleanly** — with ``resume=True`` frames whose
   row is already in the log are skipped (image files are then not even
   decoded); with ``keep_going=True`` an unreadable frame or a frame the
   pipeline rejects is logged as an error row and skipped (and retried by a
   later resume) instead of stopping the batch; Ctrl-C and a full disk stop
   the batch after removing the temporary files, leaving everything written
   so far usable by ``resume``.
5. **Progress** — a one-line bar with rate and ETA on standard error, only
   when it is a terminal (:class:`Progress`).

Notes
-----
Frame keys name the outputs and identify frames for ``resume``: the file
stem for an image (``a/frame7.png`` -> ``frame7``) and
``{video stem}_{index:06d}`` for the ``index``-th frame of a video (0-based,
in decoding order). Two inputs with the same key are rejected.

The JSON Lines log is appended one whole line per ``write`` and flushed
after every row; a line cut by a crash (power loss) is dropped when the
log is reopened.

Examples
--------
>>> import numpy as np, os, tempfile
>>> from chromaseg import io
>>> from chromaseg.batch import FrameOutput, expand_inputs, iter_frames, run_batch
>>> d = tempfile.mkdtemp()
>>> for i in range(3):
...     io.imwrite(os.path.join(d, f"f{i}.png"), np.full((4, 5, 3), 40 * i, np.uint8))
>>> paths = expand_inputs([d])
>>> [p.name for p in paths]
['f0.png', 'f1.png', 'f2.png']
>>> def mean(frame):
...     m = float(frame.image.mean())
...     return FrameOutput(images={"bright": frame.image.mean(axis=2) > 30}, row={"mean": m})
>>> out = os.path.join(d, "out")
>>> s = run_batch(iter_frames(paths), mean, out)
>>> s.processed, s.failed, sorted(os.listdir(out))[:2]
(3, 0, ['f0_bright.png', 'f1_bright.png'])
>>> run_batch(iter_frames(paths), mean, out, resume=True).skipped
3
"""

from __future__ import annotations

import contextlib
import glob
import json
import math
import os
import queue
import shutil
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from . import io
from .errors import ChromasegError, DecodeError, InvalidInputError

__all__ = [
    "IMAGE_SUFFIXES",
    "VIDEO_SUFFIXES",
    "MAX_VIDEO_PIXELS",
    "FrameRef",
    "Frame",
    "FrameOutput",
    "BatchSummary",
    "BatchError",
    "Progress",
    "ResultLog",
    "expand_inputs",
    "is_video",
    "frame_refs",
    "read_frame",
    "iter_frames",
    "zip_frames",
    "atomic_write",
    "write_png",
    "write_text",
    "run_batch",
    "serial_mapper",
]

#: File name suffixes read as still images (case-insensitive).
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff")
#: File name suffixes read as videos through PyAV (case-insensitive).
VIDEO_SUFFIXES = (".mp4", ".m4v", ".mov", ".avi", ".mkv", ".webm", ".mpg", ".mpeg", ".ts", ".wmv", ".flv")
#: Largest video frame accepted, in pixels (width x height), checked from
#: the stream header before any frame is decoded: 16384 x 16384.
MAX_VIDEO_PIXELS = 16384 * 16384


class BatchError(ChromasegError, RuntimeError):
    """A batch stopped: an unreadable frame without ``keep_going``, a full
    disk, or an output that cannot be written. The message is one line."""


# --------------------------------------------------------------------------- sources


@dataclass(frozen=True)
class FrameRef:
    """Where a frame comes from.

    Attributes
    ----------
    source : str
        The image or video file.
    index : int
        Frame number inside a video (0 for an image file).
    key : str
        Unique name of the frame: names its output files and its row.
    time : float or None
        Presentation time of a video frame in seconds from the stream's
        start (its timestamp times the stream's time base), for aligning
        frames with other logs (a GNSS receiver's); None for image files
        and frames without a timestamp.
    """

    source: str
    index: int
    key: str
    time: float | None = None


@dataclass(frozen=True)
class Frame:
    """One unit of work: one or more aligned images (a primary and a
    secondary exposure for fusion), or the reason they could not be read.

    Attributes
    ----------
    ref : FrameRef
        The first image's origin; its key is the frame's key.
    images : tuple of ndarray
        The decoded images, ``(M, N, 3)`` RGB (empty when ``error`` is set).
    error : str or None
        One-line reason the frame could not be read.
    """

    ref: FrameRef
    images: tuple[np.ndarray, ...] = ()
    error: str | None = None

    @property
    def image(self) -> np.ndarray:
        """The first image.

        Raises
        ------
        InvalidInputError
            The frame could not be read (``error`` is set).
        """
        if not self.images:
            raise InvalidInputError(f"frame {self.ref.key}: no image ({self.error})")
        return self.images[0]

    @property
    def key(self) -> str:
        """The frame's key (``ref.key``)."""
        return self.ref.key


def is_video(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is read as a video (by its suffix, see :data:`VIDEO_SUFFIXES`).

    Examples
    --------
    >>> from chromaseg.batch import is_video
    >>> is_video("drive.MP4"), is_video("frame.png")
    (True, False)
    """
    return Path(path).suffix.lower() in VIDEO_SUFFIXES


def _readable_suffix(p: Path) -> bool:
    s = p.suffix.lower()
    return s in IMAGE_SUFFIXES or s in VIDEO_SUFFIXES


def expand_inputs(items: Sequence[str | os.PathLike[str]], *, recursive: bool = False) -> list[Path]:
    """Expand files, globs and folders into an ordered list of input files.

    Parameters
    ----------
    items : sequence of str or os.PathLike
        Each is a file (kept whatever its suffix, in the given order), a
        folder (its images and videos, by :data:`IMAGE_SUFFIXES` and
        :data:`VIDEO_SUFFIXES`, sorted by name), or a glob pattern with
        ``*``, ``?`` or ``[`` (its matches, sorted by name).
    recursive : bool, optional
        Also descend into sub-folders of folders, and let ``**`` match
        across folders in globs.

    Returns
    -------
    list of pathlib.Path
        In order; a file named twice is kept once (its first place).

    Raises
    ------
    InvalidInputError
        ``items`` is empty, a file does not exist, a folder holds no image
        or video, or a glob matches nothing.

    Examples
    --------
    >>> import os, tempfile
    >>> from chromaseg.batch import expand_inputs
    >>> d = tempfile.mkdtemp()
    >>> for n in ("b.png", "a.png", "notes.txt"):
    ...     open(os.path.join(d, n), "wb").close()
    >>> [p.name for p in expand_inputs([d])]
    ['a.png', 'b.png']
    >>> [p.name for p in expand_inputs([os.path.join(d, "*.txt")])]
    ['notes.txt']
    """
    if isinstance(items, (str, os.PathLike)):
        items = [items]
    if len(items) == 0:
        raise InvalidInputError("inputs: expected at least one file, folder or glob, got none")
    out: list[Path] = []
    seen: set[Path] = set()

    def add(p: Path) -> None:
        if p not in seen:
            seen.add(p)
            out.append(p)

    for item in items:
        s = os.fspath(item)
        p = Path(s)
        if p.is_dir():
            found = sorted(q for q in (p.rglob("*") if recursive else p.iterdir())
                           if q.is_file() and _readable_suffix(q))
            if not found:
                raise InvalidInputError(f"{s}: the folder holds no image or video "
                                        f"({', '.join(IMAGE_SUFFIXES + VIDEO_SUFFIXES[:3])}, ...)")
            for q in found:
                add(q)
        elif p.exists():
            add(p)
        elif glob.has_magic(s):
            matches = sorted(glob.glob(s, recursive=recursive))
            files = [Path(m) for m in matches if Path(m).is_file()]
            if not files:
                raise InvalidInputError(f"{s}: the pattern matches no file")
            for q in files:
                add(q)
        else:
            raise InvalidInputError(f"{s}: no such file or folder")
    return out


def _open_video(path: str) -> Any:
    try:
        import av
    except ImportError as e:
        raise InvalidInputError(
            f"{path}: reading videos needs PyAV; install the video extra: pip install 'chromaseg[video]'"
        ) from e
    try:
        container = av.open(path, metadata_errors="ignore")
    except (av.error.FFmpegError, OSError, UnicodeDecodeError) as e:
        raise DecodeError(f"{path}: not a readable video ({_one_line(e)})") from e
    if not container.streams.video:
        container.close()
        raise DecodeError(f"{path}: the file holds no video stream")
    stream = container.streams.video[0]
    w, h = int(stream.codec_context.width or 0), int(stream.codec_context.height or 0)
    if w * h > MAX_VIDEO_PIXELS:
        container.close()
        raise DecodeError(f"{path}: frames of {w}x{h} exceed the limit of {MAX_VIDEO_PIXELS} pixels")
    stream.thread_type = "AUTO"
    return container


def _one_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return text[0] if text else type(e).__name__


def _video_frames(path: str, stem: str) -> Iterator[tuple[FrameRef, np.ndarray | None, str | None]]:
    """Decode a video frame by frame; a packet that fails to decode gives an
    error item and decoding goes on (a corrupt frame, not a corrupt file)."""
    import av

    container = _open_video(path)
    index = 0
    failures = 0
    try:
        stream = container.streams.video[0]
        packets = container.demux(stream)
        while True:
            try:
                packet = next(packets)
            except StopIteration:
                break
            except (av.error.FFmpegError, OSError) as e:
                # The container itself is unreadable from here on.
                yield FrameRef(path, index, f"{stem}_{index:06d}"), None, f"{path}: demuxing failed ({_one_line(e)})"
                return
            try:
                decoded = packet.decode()
            except (av.error.FFmpegError, ValueError) as e:
                failures += 1
                yield FrameRef(path, index, f"{stem}_{index:06d}"), None, \
                    f"{path}: frame {index}: corrupt ({_one_line(e)})"
                index += 1
                if failures > 1000:
                    return
                continue
            for vf in decoded:
                if vf.width * vf.height > MAX_VIDEO_PIXELS:
                    yield FrameRef(path, index, f"{stem}_{index:06d}"), None, \
                        f"{path}: frame {index}: {vf.width}x{vf.height} exceeds {MAX_VIDEO_PIXELS} pixels"
                else:
                    t = None if vf.pts is None or vf.time_base is None else float(vf.pts * vf.time_base)
                    yield FrameRef(path, index, f"{stem}_{index:06d}", t), vf.to_ndarray(format="rgb24"), None
                index += 1
    finally:
        container.close()


def frame_refs(paths: Sequence[str | os.PathLike[str]]) -> list[FrameRef] | None:
    """The frames of image files, without decoding; None when a video is
    among ``paths`` (its frame count is known only by decoding it).

    Raises
    ------
    InvalidInputError
        Two files share a stem (their outputs would collide).

    Examples
    --------
    >>> from chromaseg.batch import frame_refs
    >>> [r.key for r in frame_refs(["a/x.png", "b/y.jpg"])]
    ['x', 'y']
    """
    if any(is_video(p) for p in paths):
        return None
    refs = [FrameRef(os.fspath(p), 0, Path(p).stem) for p in paths]
    _check_unique([r.key for r in refs], [r.source for r in refs])
    return refs


def _check_unique(keys: Sequence[str], sources: Sequence[str]) -> None:
    first: dict[str, str] = {}
    for k, s in zip(keys, sources):
        if k in first and first[k] != s:
            raise InvalidInputError(f"inputs: {first[k]} and {s} have the same name {k!r}; "
                                    f"their outputs would overwrite each other (rename one)")
        first.setdefault(k, s)


def read_frame(ref: FrameRef | str | os.PathLike[str]) -> np.ndarray:
    """Read one image file as ``(M, N, 3)`` RGB with :func:`chromaseg.io.imread`
    and its decoding limits.

    Raises
    ------
    DecodeError, OSError, InvalidInputError
        As :func:`chromaseg.io.imread`.
    """
    source = ref.source if isinstance(ref, FrameRef) else os.fspath(ref)
    return io.imread(source)


def _decode_error(source: str, e: BaseException) -> str:
    if isinstance(e, OSError) and e.strerror:
        return f"{source}: {e.strerror}"
    msg = _one_line(e)
    return msg if source in msg else f"{source}: {msg}"


def _iter_sync(paths: Sequence[str | os.PathLike[str]], skip: Callable[[FrameRef], bool] | None,
               decode_images: bool = True) -> Iterator[Frame]:
    stems: dict[str, str] = {}
    for p in paths:
        s = os.fspath(p)
        stem = Path(s).stem
        if stems.setdefault(stem, s) != s:
            _check_unique([stem, stem], [stems[stem], s])
        if is_video(s):
            try:
                for ref, img, err in _video_frames(s, stem):
                    if skip is not None and skip(ref):
                        yield Frame(ref, (), "skipped")
                    elif img is None:
                        yield Frame(ref, (), err)
                    else:
                        yield Frame(ref, (img,))
            except (ChromasegError, OSError) as e:
                yield Frame(FrameRef(s, 0, f"{stem}_{0:06d}"), (), _decode_error(s, e))
            continue
        ref = FrameRef(s, 0, stem)
        if skip is not None and skip(ref):
            yield Frame(ref, (), "skipped")
            continue
        if not decode_images:
            yield Frame(ref)
            continue
        try:
            yield Frame(ref, (read_frame(ref),))
        except (ChromasegError, OSError) as e:
            yield Frame(ref, (), _decode_error(s, e))


_END = object()


def _prefetch(it: Iterator[Frame], depth: int) -> Iterator[Frame]:
    """Run ``it`` in a daemon thread, ``depth`` frames ahead."""
    q: queue.Queue[Any] = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def work() -> None:
        try:
            for item in it:
                while not stop.is_set():
                    try:
                        q.put(item, timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if stop.is_set():
                    return
            q.put(_END)
        except BaseException as e:  # handed to the consumer, raised there
            q.put(e)

    t = threading.Thread(target=work, name="chromaseg-prefetch", daemon=True)
    t.start()
    try:
        while True:
            item = q.get()
            if item is _END:
                return
            if isinstance(item, BaseException):
                raise item
            yield item
    finally:
        stop.set()


def iter_frames(paths: Sequence[str | os.PathLike[str]], *, prefetch: int = 2,
                skip: Callable[[FrameRef], bool] | None = None, decode_images: bool = True) -> Iterator[Frame]:
    """Decode image files and videos frame by frame, ahead of the consumer.

    Parameters
    ----------
    paths : sequence of str or os.PathLike
        Image and video files (see :func:`expand_inputs`), in order.
    prefetch : int, optional
        Frames decoded ahead in a background thread (0: decode in the
        caller's thread). 1 to 64.
    skip : callable, optional
        ``skip(ref) -> bool``: frames for which it is true are yielded
        without images and with ``error="skipped"``; image files are then
        not read (used by ``resume``).
    decode_images : bool, optional
        False: image files are not read here but yielded as frames without
        images and without error (references that
        :func:`chromaseg.parallel.frame_mapper` has the workers read).
        Video frames are always decoded.

    Yields
    ------
    Frame
        With its image, or with ``error`` set when it cannot be read (a
        missing, corrupt or too large file; a corrupt video packet).

    Raises
    ------
    InvalidInputError
        ``prefetch`` out of range; two inputs share a key (raised when the
        second is reached).

    Notes
    -----
    Memory is bounded by ``prefetch + 1`` decoded frames whatever the
    number of inputs.

    Examples
    --------
    >>> import numpy as np, os, tempfile
    >>> from chromaseg import io
    >>> from chromaseg.batch import iter_frames
    >>> d = tempfile.mkdtemp(); p = os.path.join(d, "x.png")
    >>> io.imwrite(p, np.zeros((2, 3, 3), np.uint8))
    >>> [(f.key, f.image.shape, f.error) for f in iter_frames([p])]
    [('x', (2, 3, 3), None)]
    >>> ["No such file" in f.error for f in iter_frames([os.path.join(d, "gone.png")])]
    [True]
    """
    if isinstance(prefetch, bool) or not isinstance(prefetch, (int, np.integer)) or not 0 <= prefetch <= 64:
        raise InvalidInputError(f"prefetch: expected an int in 0..64, got {prefetch!r}")
    it = _iter_sync(list(paths), skip, bool(decode_images))
    return _prefetch(it, int(prefetch)) if prefetch > 0 else it


def zip_frames(*streams: Iterable[Frame]) -> Iterator[Frame]:
    """Combine aligned frame streams into frames of several images (the
    first stream's key), e.g. primary and secondary exposures.

    Raises
    ------
    InvalidInputError
        The streams do not have the same length.

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.batch import Frame, FrameRef, zip_frames
    >>> a = [Frame(FrameRef("a.png", 0, "a"), (np.zeros(1),))]
    >>> b = [Frame(FrameRef("b.png", 0, "b"), (np.ones(1),))]
    >>> [len(f.images) for f in zip_frames(a, b)]
    [2]
    """
    iters = [iter(s) for s in streams]
    n = 0
    while True:
        items: list[Frame | None] = []
        for it in iters:
            try:
                items.append(next(it))
            except StopIteration:
                items.append(None)
        if all(i is None for i in items):
            return
        if any(i is None for i in items):
            lengths = ", ".join("ended" if i is None else "more" for i in items)
            raise InvalidInputError(f"inputs: the frame streams have different lengths: after {n} frames ({lengths})")
        frames = [i for i in items if i is not None]
        first = frames[0]
        errors = [f.error for f in frames if f.error is not None]
        if errors:
            err = "skipped" if all(e == "skipped" for e in errors) else next(e for e in errors if e != "skipped")
            yield Frame(first.ref, (), err)
        else:
            yield Frame(first.ref, tuple(im for f in frames for im in f.images))
        n += 1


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
    final = Path(path)
    tmp = final.with_name(f".{final.name}.{os.getpid()}.{threading.get_ident() % 100000}.tmp{final.suffix}")
    try:
        yield tmp
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_png(path: str | os.PathLike[str], image: Any) -> None:
    """Write ``image`` as PNG with :func:`chromaseg.io.imwrite`, atomically
    (see :func:`atomic_write`).

    Raises
    ------
    OSError
        The file cannot be written (its ``filename`` is ``path``, not the
        temporary name); nothing is left under either name.
    """
    try:
        with atomic_write(path) as tmp:
            io.imwrite(tmp, image)
    except OSError as e:
        raise OSError(e.errno, e.strerror or _one_line(e), os.fspath(path)) from e


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write UTF-8 text atomically (see :func:`atomic_write`)."""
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
    out = Path(output)
    if out.exists() and not out.is_dir():
        raise BatchError(f"{out}: the output exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BatchError(f"{out}: cannot create the output folder ({e.strerror or e})") from e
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


__all__.append("resume_filter")
__all__.append("FRAME_ERRORS")
