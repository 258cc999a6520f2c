"""Frame sources of :mod:`chromaseg.batch`: inputs expanded, images and
video frames decoded one frame ahead."""

from __future__ import annotations

import glob
import os
import queue
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import io
from .._validate import bool_param
from ..errors import ChromasegError, DecodeError, InvalidDtypeError, InvalidInputError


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


def _path_arg(path: Any, name: str) -> str:
    """One file or folder name, as :func:`chromaseg.io.imread` accepts it."""
    try:
        return io._path(path)
    except (InvalidInputError, InvalidDtypeError) as e:
        raise type(e)(str(e).replace("path:", f"{name}:", 1)) from None


def _path_list(items: Any, name: str) -> list[str]:
    """A sequence of file names (not a single string)."""
    if isinstance(items, (str, bytes, os.PathLike)) or not isinstance(items, Iterable) or isinstance(items, np.ndarray):
        raise InvalidDtypeError(f"{name}: expected a sequence of file names, got {type(items).__name__}")
    return [_path_arg(p, f"{name}[{i}]") for i, p in enumerate(items)]


def is_video(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is read as a video (by its suffix, see :data:`VIDEO_SUFFIXES`).

    Examples
    --------
    >>> from chromaseg.batch import is_video
    >>> is_video("drive.MP4"), is_video("frame.png")
    (True, False)
    """
    path = _path_arg(path, "path")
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
        ``*``, ``?`` or ``[`` (its matches, sorted by name). Hidden files
        (names starting with ``.``, such as temporary outputs) are not
        taken from folders.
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
    if not isinstance(items, (str, os.PathLike)):
        items = _path_list(items, "items")
    recursive = bool_param("recursive", recursive)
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
                           if q.is_file() and _readable_suffix(q) and not q.name.startswith("."))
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


def count_frames(paths: Sequence[str | os.PathLike[str]]) -> int | None:
    """Frames that :func:`iter_frames` will yield for ``paths``, from the
    files' headers (one per image file; a video's frame count as its
    container declares it), for a progress bar's ETA; None when a video
    declares none (or cannot be opened: the batch reports it later).

    Examples
    --------
    >>> from chromaseg.batch import count_frames
    >>> count_frames(["a.png", "b.jpg"])
    2
    """
    paths = _path_list(paths, "paths")
    n = 0
    for p in paths:
        if not is_video(p):
            n += 1
            continue
        try:
            container = _open_video(os.fspath(p))
        except (ChromasegError, OSError):
            return None
        try:
            declared = int(container.streams.video[0].frames or 0)
        finally:
            container.close()
        if declared <= 0:
            return None
        n += declared
    return n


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
    paths = _path_list(paths, "paths")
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
    if not isinstance(ref, FrameRef):
        ref = _path_arg(ref, "ref")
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

    def put(item: Any) -> bool:
        """Hand ``item`` over unless the consumer has gone (stop set): a
        blocking put would leave this thread waiting forever on a stream
        that nobody reads any more."""
        while not stop.is_set():
            try:
                q.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def work() -> None:
        try:
            for item in it:
                if not put(item):
                    return
            put(_END)
        except BaseException as e:  # handed to the consumer, raised there
            put(e)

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
    paths = _path_list(paths, "paths")
    decode_images = bool_param("decode_images", decode_images)
    if skip is not None and not callable(skip):
        raise InvalidInputError(f"skip: expected a callable or None, got {type(skip).__name__}")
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
