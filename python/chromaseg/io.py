"""Reading and writing image files (PNG, JPEG, TIFF in; PNG out).

Decoding runs in Rust (the ``image`` crate) with the interpreter released.
Nothing here ever executes code from a file.
"""

from __future__ import annotations

import os
from typing import Any, Literal

import numpy as np

from . import _core
from ._validate import as_array, int_param
from .errors import InvalidDtypeError, InvalidInputError

__all__ = ["imread", "imwrite", "MAX_PIXELS"]

Mode = Literal["rgb", "gray", "unchanged"]

#: Default pixel limit of :func:`imread`: 2**26 = 67 108 864 pixels (8192 x 8192).
MAX_PIXELS: int = 1 << 26

#: Pixels converted to grey per block (bounds the float64 temporaries).
_GRAY_BLOCK = 1 << 20


def imread(path: str | os.PathLike[str], *, mode: Mode = "rgb", max_pixels: int | None = MAX_PIXELS) -> np.ndarray:
    """Read a PNG, JPEG or TIFF image.

    The format is recognised from the file's content. Sample depth is kept:
    8-bit files give uint8, 16-bit files uint16 (float TIFFs float32).
    Pixels are returned as stored (no EXIF rotation, no colour management:
    camera images are taken to be sRGB).

    Parameters
    ----------
    path : str or os.PathLike
        File to read.
    mode : {"rgb", "gray", "unchanged"}, optional
        ``"rgb"`` (default) returns ``(M, N, 3)``: grey images are replicated
        to three channels and an alpha channel is dropped (not composited:
        camera frames carry no meaningful alpha). ``"gray"`` returns
        ``(M, N)``: colour is converted to BT.601 luma
        (0.299 R + 0.587 G + 0.114 B, rounded half up in the file's dtype),
        alpha dropped. ``"unchanged"`` returns what the file holds:
        ``(M, N)`` for grey, ``(M, N, 2)``, ``(M, N, 3)`` or ``(M, N, 4)``.
    max_pixels : int or None, optional
        Largest accepted width x height (default :data:`MAX_PIXELS`, 2**26,
        i.e. 8192 x 8192: at most 512 MiB of 16-bit RGBA samples). The
        size a file *declares* is checked before any pixel memory is
        allocated, so a small file claiming a huge image (a decompression
        bomb) fails at once instead of exhausting memory; the decoder's own
        allocation limit is set to 8 bytes per allowed pixel. ``None``
        disables the check (only for trusted files). Files that are not
        regular files (pipes, devices) are read up to 256 MiB.

    Returns
    -------
    ndarray
        The image, C-contiguous.

    Raises
    ------
    FileNotFoundError, PermissionError, IsADirectoryError, OSError
        The file cannot be read.
    DecodeError
        The file is not a PNG, JPEG or TIFF image, or is corrupt or truncated.
    ImageTooLargeError
        The file declares more than ``max_pixels`` pixels (a
        :class:`DecodeError`), or a stream exceeds the read limit.
    InvalidInputError
        Unknown ``mode`` or a ``max_pixels`` that is not a positive int.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> from chromaseg.io import imread, imwrite
    >>> path = os.path.join(tempfile.mkdtemp(), "grey.png")
    >>> imwrite(path, np.full((2, 3), 7, dtype=np.uint8))
    >>> imread(path).shape, imread(path, mode="gray").shape
    ((2, 3, 3), (2, 3))
    """
    if mode not in ("rgb", "gray", "unchanged"):
        raise InvalidInputError(f"mode: expected 'rgb', 'gray' or 'unchanged', got {mode!r}")
    limit = 0 if max_pixels is None else int_param("max_pixels", max_pixels, 1, 2**63 - 1)
    a = _core.imread(_path(path), limit)
    channels = a.shape[2]
    if mode == "unchanged":
        return a[:, :, 0] if channels == 1 else a
    colour = a[:, :, :3] if channels >= 3 else a[:, :, :1]
    if mode == "rgb":
        if channels < 3:
            return np.ascontiguousarray(np.repeat(colour, 3, axis=2))
        return a if channels == 3 else np.ascontiguousarray(colour)
    if channels < 3:
        return np.ascontiguousarray(colour[:, :, 0])
    return _luma(colour)


def _luma(colour: np.ndarray) -> np.ndarray:
    """BT.601 luma of ``(M, N, 3)`` samples in the input's dtype, in blocks of
    rows so that the float64 temporaries stay small whatever the image size."""
    weights = np.array([0.299, 0.587, 0.114])
    out = np.empty(colour.shape[:2], dtype=colour.dtype)
    rows = max(1, _GRAY_BLOCK // max(1, colour.shape[1]))
    for r in range(0, colour.shape[0], rows):
        y = colour[r : r + rows].astype(np.float64) @ weights
        if colour.dtype.kind != "f":
            np.floor(y + 0.5, out=y)
        out[r : r + rows] = y
    return out


def imwrite(path: str | os.PathLike[str], image: Any) -> None:
    """Write an image as PNG.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; written as PNG whatever its extension.
    image : (M, N) or (M, N, C) array_like
        C = 1 (grey), 2 (grey + alpha), 3 (RGB) or 4 (RGBA). uint8 and uint16
        are written as they are; bool is written as 0 / 255; floats must lie
        in [0, 1] and are written as uint8, rounded half up.

    Raises
    ------
    InvalidDtypeError
        Another dtype (signed integers, complex, ...).
    InvalidInputError
        Wrong shape, or floats outside [0, 1] or NaN.
    EncodeError, OSError
        The file cannot be encoded or written.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> from chromaseg.io import imread, imwrite
    >>> path = os.path.join(tempfile.mkdtemp(), "mask.png")
    >>> imwrite(path, np.array([[True, False]]))
    >>> imread(path, mode="unchanged")
    array([[255,   0]], dtype=uint8)
    """
    a = as_array(image, "image")
    if a.ndim == 2:
        a = a[:, :, np.newaxis]
    if a.ndim != 3 or a.shape[2] not in (1, 2, 3, 4):
        raise InvalidInputError(f"image: expected shape (M, N) or (M, N, 1|2|3|4), got {a.shape}")
    if a.dtype == np.bool_:
        a = a.astype(np.uint8) * np.uint8(255)
    elif a.dtype.kind == "f":
        if not np.all((a >= 0) & (a <= 1)):
            raise InvalidInputError("image: float images must lie in [0, 1] (and contain no NaN) to be written")
        a = np.floor(a.astype(np.float64) * 255 + 0.5).astype(np.uint8)
    elif a.dtype not in (np.uint8, np.uint16):
        raise InvalidDtypeError(f"image: expected uint8, uint16, bool or float in [0, 1], got {a.dtype}")
    _core.imwrite_png(_path(path), np.ascontiguousarray(a))


def _path(path: Any) -> str:
    """``os.fspath`` as a documented error (bytes paths are decoded)."""
    try:
        p = os.fspath(path)
    except TypeError:
        raise InvalidDtypeError(f"path: expected a str or os.PathLike, got {type(path).__name__}") from None
    if isinstance(p, bytes):
        p = os.fsdecode(p)
    if not p or "\x00" in p:
        raise InvalidInputError(f"path: expected a non-empty file name without NUL characters, got {p!r}")
    return p
