"""Learning databases of :mod:`chromaseg.sky` and their versioned ``.npz`` file format."""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import __version__, metrics
from .._validate import _describe, as_array, float_param, int_param, label_image, mask_array, real_array
from ..errors import DatabaseError, InvalidDtypeError, InvalidInputError
from .params import descriptor_info

# -------------------------------------------------------- learning database

#: Format name recorded in every database / model file.
FORMAT = "chromaseg-sky"
#: Version of the file format written by this release (files of a newer
#: version are refused). Version 2 adds the model's ROI policy (header
#: ``roi_policy`` and the optional ``roi_mask`` member); version-1 models
#: load with the policy ``"none"``.
FORMAT_VERSION = 2

#: ROI policies a model can remember (:attr:`SkyClassifier.roi_policy`).
ROI_POLICIES = ("none", "auto", "mask")


def region_targets(
    labels: Any, mask: Any, roi: Any = None, *, purity: float = 0.9, min_pixels: int = 20
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The learning label of every region of a labelled image.

    A region is sky when most of its pixels inside ``roi`` are sky in
    ``mask``. It is kept for learning when its majority class holds at
    least ``purity`` of those pixels (mixed regions are left out) and it has
    at least ``min_pixels`` of them.

    Returns
    -------
    sky : (R,) ndarray of bool
    keep : (R,) ndarray of bool
    fraction : (R,) ndarray of float64
        Sky fraction of each region's valid pixels (0 for empty regions).

    Examples
    --------
    >>> import numpy as np
    >>> from chromaseg.sky import region_targets
    >>> lab = np.array([[0, 0, 1, 1, 1, 1]]); sky = np.array([[1, 1, 1, 0, 0, 0]], bool)
    >>> region_targets(lab, sky, purity=0.7, min_pixels=1)[:2]
    (array([ True, False]), array([ True,  True]))
    """
    lab, n = label_image(labels)
    t = mask_array(mask, (lab.shape[0], lab.shape[1]), "mask")
    if t is None:
        raise InvalidInputError("mask: expected an (M, N) boolean array, got None")
    r = mask_array(roi, (lab.shape[0], lab.shape[1]), "roi")
    purity = float_param("purity", purity, 0.5, 1.0)
    min_pixels = int_param("min_pixels", min_pixels, 0, 2**62)
    total, pos = metrics._region_counts(lab, t, r, n)
    frac = np.divide(pos, total, out=np.zeros(total.size), where=total > 0)
    sky = (total > 0) & (2 * pos >= total)
    keep = (total >= max(1, min_pixels)) & (np.maximum(frac, 1.0 - frac) >= purity)
    return sky, keep, frac


def _header_bytes(header: dict[str, Any]) -> np.ndarray:
    return np.frombuffer(json.dumps(header, sort_keys=True).encode("utf-8"), dtype=np.uint8)


@dataclass
class LearningDatabase:
    """The learning regions of both classes for one descriptor.

    ``hist`` holds the square-rooted normalised histograms (one row per
    region), ``sky`` their class, ``sizes`` their pixel counts and
    ``source`` the index of the image each came from. The descriptor's name
    and parameters (``params``) are recorded; a database can only be used
    with the same descriptor and parameters.

    File format (:meth:`save`): an uncompressed ``.npz`` (a zip of ``.npy``
    arrays, read with ``allow_pickle=False``, so loading never executes
    code) holding ``header`` (UTF-8 JSON as uint8: ``format``
    = :data:`FORMAT`, ``version`` = :data:`FORMAT_VERSION`, ``kind``,
    ``descriptor``, ``params``, ``n_bins``, ``n_regions``, the writing
    ``chromaseg`` version), ``hist`` (float32), ``sky`` (bool), ``sizes``
    (int64) and ``source`` (int64). A model file (:meth:`SkyClassifier.save`)
    adds the classifier settings to the header and ``refine_table``.
    """

    descriptor: str
    params: dict[str, Any]
    hist: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), np.float32))
    sky: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    sizes: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    source: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    def __post_init__(self) -> None:
        self.descriptor = descriptor_info(self.descriptor).name
        self.hist = np.ascontiguousarray(self.hist, dtype=np.float32)
        self.sky = np.asarray(self.sky, dtype=bool)
        self.sizes = np.asarray(self.sizes, dtype=np.int64)
        self.source = np.asarray(self.source, dtype=np.int64)
        n = self.hist.shape[0]
        if self.hist.ndim != 2 or not (self.sky.shape == self.sizes.shape == self.source.shape == (n,)):
            raise DatabaseError("database: hist, sky, sizes and source do not describe the same regions")
        if n and not np.isfinite(self.hist).all():
            raise DatabaseError("database: histograms contain NaN or infinite values")

    def __len__(self) -> int:
        return int(self.hist.shape[0])

    @property
    def n_bins(self) -> int:
        """Bins per region histogram."""
        return int(self.hist.shape[1])

    @property
    def n_sky(self) -> int:
        """Number of sky regions."""
        return int(self.sky.sum())

    @property
    def n_other(self) -> int:
        """Number of non-sky regions."""
        return len(self) - self.n_sky

    def check_compatible(self, descriptor: str, params: dict[str, Any], n_bins: int | None = None) -> None:
        """Raise :class:`DatabaseError` unless built with this descriptor."""
        name = descriptor_info(descriptor).name
        if name != self.descriptor or _canon(params) != _canon(self.params):
            raise DatabaseError(
                f"database: built with descriptor {self.descriptor!r} {self.params}, "
                f"used with {name!r} {params}"
            )
        if n_bins is not None and len(self) and n_bins != self.n_bins:
            raise DatabaseError(f"database: has {self.n_bins} bins per region, the descriptor gives {n_bins}")

    def add(self, hist: Any, sky: Any, sizes: Any = None, source: int | Any = 0) -> None:
        """Append learning regions (rows of square-rooted histograms)."""
        h = real_array(hist, "hist", ndim=2, dtype=np.float32)
        if h.size and (h.min() < 0 or h.max() > 1):
            raise InvalidInputError("hist: square-rooted normalised histograms lie in [0, 1]")
        if len(self) and h.shape[1] != self.n_bins:
            raise DatabaseError(f"database: has {self.n_bins} bins per region, got {h.shape[1]}")
        y = as_array(sky, "sky")
        if y.dtype != np.bool_ or y.ndim != 1 or y.size != h.shape[0]:
            raise InvalidInputError(f"sky: expected {h.shape[0]} booleans, got {_describe(y)}")
        n = h.shape[0]
        s = np.zeros(n, np.int64) if sizes is None else real_array(sizes, "sizes", ndim=1, dtype=np.int64)
        src = real_array(np.broadcast_to(as_array(source, "source"), (n,)) if np.ndim(source) == 0 else source,
                         "source", ndim=1, dtype=np.int64)
        if s.size != n or src.size != n:
            raise InvalidInputError(f"sizes, source: expected {n} values each, got {s.size} and {src.size}")
        self.hist = h if not len(self) else np.concatenate([self.hist, h])
        self.sky = np.concatenate([self.sky, y])
        self.sizes = np.concatenate([self.sizes, s])
        self.source = np.concatenate([self.source, src])

    def extend(self, other: LearningDatabase) -> None:
        """Append another database built with the same descriptor."""
        self.check_compatible(other.descriptor, other.params, other.n_bins)
        self.add(other.hist, other.sky, other.sizes, other.source)

    def subset(self, keep: Any) -> LearningDatabase:
        """A new database with the rows selected by ``keep``."""
        k = as_array(keep, "keep")
        if k.dtype == np.bool_:
            if k.shape != (len(self),):
                raise InvalidInputError(f"keep: a boolean selection needs shape ({len(self)},), got {k.shape}")
        elif k.dtype.kind in "ui" and k.ndim == 1:
            if k.size and (int(k.min()) < 0 or int(k.max()) >= len(self)):
                raise InvalidInputError(f"keep: indices must lie in [0, {len(self)}), got [{k.min()}, {k.max()}]")
        else:
            raise InvalidInputError(f"keep: expected a boolean mask or 1-D integer indices, got {_describe(k)}")
        return LearningDatabase(
            self.descriptor, dict(self.params), self.hist[k], self.sky[k], self.sizes[k], self.source[k]
        )

    def header(self) -> dict[str, Any]:
        """The JSON header written by :meth:`save`."""
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "kind": "database",
            "descriptor": self.descriptor,
            "params": _canon(self.params),
            "n_bins": self.n_bins,
            "n_regions": len(self),
            "chromaseg": __version__,
        }

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"hist": self.hist, "sky": self.sky, "sizes": self.sizes, "source": self.source}

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the database (format in the class docstring)."""
        _write(path, self.header(), self._arrays())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> LearningDatabase:
        """Read a database written by :meth:`save` (or a model's database).

        Raises
        ------
        DatabaseError
            Not a chromaseg file, a newer format version, missing or
            inconsistent arrays, a corrupt file.
        """
        header, arrays = _read(path)
        return cls._from(header, arrays)

    @classmethod
    def _from(cls, header: dict[str, Any], arrays: dict[str, np.ndarray]) -> LearningDatabase:
        try:
            db = cls(
                str(header["descriptor"]),
                dict(header["params"]),
                arrays["hist"],
                arrays["sky"],
                arrays["sizes"],
                arrays["source"],
            )
        except KeyError as e:
            raise DatabaseError(f"database: the file lacks {e.args[0]!r}") from None
        except (InvalidInputError, InvalidDtypeError, TypeError, ValueError) as e:
            if isinstance(e, DatabaseError):
                raise
            raise DatabaseError(f"database: {e}") from None
        if len(db) != int(header.get("n_regions", -1)) or (len(db) and db.n_bins != int(header.get("n_bins", -1))):
            raise DatabaseError("database: the header does not match the arrays (truncated or edited file)")
        if arrays["hist"].dtype != np.float32:
            raise DatabaseError(f"database: hist must be float32, got {arrays['hist'].dtype}")
        return db


def _canon(params: dict[str, Any]) -> dict[str, Any]:
    """Parameters as JSON would round-trip them (tuples become lists)."""
    out: dict[str, Any] = json.loads(json.dumps(params, sort_keys=True))
    return out


def _write(path: str | os.PathLike[str], header: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    p = os.fspath(path)
    with open(p, "wb") as f:
        np.savez(f, header=_header_bytes(header), **arrays)  # type: ignore[arg-type]


#: Most bytes of array data a database or model file may declare (1 GiB).
MAX_FILE_BYTES = 1 << 30
#: The arrays a database / model file may hold, and their dtypes.
_MEMBERS = {"header": "u1", "hist": "f4", "sky": "b1", "sizes": "i8", "source": "i8", "refine_table": "f4",
            "roi_mask": "b1"}


def _check_members(p: str, f: Any) -> None:
    """Check every member of the archive before numpy allocates anything:
    known names, ``.npy`` headers of the expected dtype, declared sizes that
    match the stored bytes and stay under :data:`MAX_FILE_BYTES` in total."""
    total = 0
    with zipfile.ZipFile(f) as zf:
        for info in zf.infolist():
            name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            if name not in _MEMBERS:
                raise DatabaseError(f"{p}: unexpected member {info.filename!r}")
            with zf.open(info) as m:
                version = np.lib.format.read_magic(m)
                if version == (1, 0):
                    shape, fortran, dtype = np.lib.format.read_array_header_1_0(m)
                elif version in ((2, 0), (3, 0)):
                    shape, fortran, dtype = np.lib.format.read_array_header_2_0(m)
                else:
                    raise DatabaseError(f"{p}: member {name!r} has .npy version {version}")
                offset = m.tell()
            if dtype.str.lstrip("<>|=") != _MEMBERS[name] or dtype.fields is not None or dtype.hasobject:
                raise DatabaseError(f"{p}: member {name!r} has dtype {dtype}, expected {np.dtype(_MEMBERS[name])}")
            n = 1
            for d in shape:
                n *= int(d)
            nbytes = n * dtype.itemsize
            total += nbytes
            if nbytes != info.file_size - offset or total > MAX_FILE_BYTES:
                raise DatabaseError(
                    f"{p}: member {name!r} declares shape {shape} ({nbytes} bytes) but stores "
                    f"{info.file_size - offset} bytes (limit {MAX_FILE_BYTES} in all)"
                )


def _read(path: str | os.PathLike[str]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    p = os.fspath(path)
    with open(p, "rb") as f:
        if f.read(4) != b"PK\x03\x04":
            raise DatabaseError(f"{p}: not a chromaseg database (not an .npz archive)")
        f.seek(0)
        try:
            _check_members(p, f)
            f.seek(0)
            with np.load(f, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except DatabaseError:
            raise
        except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError, TypeError, RuntimeError) as e:
            raise DatabaseError(f"{p}: not a readable chromaseg database ({type(e).__name__}: {e})") from None
    if "header" not in arrays:
        raise DatabaseError(f"{p}: not a chromaseg database (no header)")
    try:
        header = json.loads(arrays.pop("header").tobytes().decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as e:
        raise DatabaseError(f"{p}: corrupt header ({e})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        fmt = header.get("format") if isinstance(header, dict) else type(header).__name__
        raise DatabaseError(f"{p}: not a chromaseg sky database (format {fmt!r})")
    v = header.get("version")
    if not isinstance(v, int) or isinstance(v, bool) or v < 1 or v > FORMAT_VERSION:
        raise DatabaseError(f"{p}: format version {v!r}; this chromaseg reads versions 1..{FORMAT_VERSION}")
    for key, kind in (("descriptor", str), ("params", dict), ("n_bins", int), ("n_regions", int)):
        val = header.get(key)
        if not isinstance(val, kind) or isinstance(val, bool):
            raise DatabaseError(f"{p}: header field {key!r} must be a {kind.__name__}, got {val!r}")
    return header, arrays
