"""Exceptions raised by chromaseg.

Every error chromaseg raises on purpose is a :class:`ChromasegError`, and also
an instance of the built-in exception a caller would expect, so both
``except chromaseg.ChromasegError`` and ``except ValueError`` work.
"""

from __future__ import annotations

__all__ = [
    "ChromasegError",
    "InvalidInputError",
    "InvalidDtypeError",
    "DecodeError",
    "ImageTooLargeError",
    "EncodeError",
    "InternalError",
    "DatabaseError",
]


class ChromasegError(Exception):
    """Base class of every chromaseg exception."""


class InvalidInputError(ChromasegError, ValueError):
    """An argument has the wrong shape, channel count, range or value."""


class InvalidDtypeError(ChromasegError, TypeError):
    """An array has a dtype, or an argument a type, that the function does
    not accept."""


class DecodeError(ChromasegError, ValueError):
    """A file is not a decodable image (unknown format, corrupt or truncated)."""


class ImageTooLargeError(DecodeError):
    """A file declares more pixels than the reader's ``max_pixels`` limit (a
    decompression-bomb guard), or a stream is longer than the read limit.
    Raised before the pixels are allocated."""


class EncodeError(ChromasegError, OSError):
    """An image could not be encoded or written."""


class InternalError(ChromasegError, RuntimeError):
    """A bug in chromaseg's native core (a caught Rust panic). Please report it."""


class DatabaseError(ChromasegError, ValueError):
    """A learning database or model file is corrupt, of an unknown format or
    version, or does not match the descriptor it is used with."""
