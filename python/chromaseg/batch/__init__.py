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

from ._output import Progress, ResultLog, atomic_write, remove_stale_temporaries, write_png, write_text
from ._run import FRAME_ERRORS, BatchSummary, FrameOutput, Mapper, resume_filter, run_batch, serial_mapper
from ._sources import (
    IMAGE_SUFFIXES,
    MAX_VIDEO_PIXELS,
    VIDEO_SUFFIXES,
    BatchError,
    Frame,
    FrameRef,
    _decode_error,
    _one_line,
    count_frames,
    expand_inputs,
    frame_refs,
    is_video,
    iter_frames,
    read_frame,
    zip_frames,
)

__all__ = [
    "IMAGE_SUFFIXES",
    "VIDEO_SUFFIXES",
    "MAX_VIDEO_PIXELS",
    "FRAME_ERRORS",
    "FrameRef",
    "Frame",
    "FrameOutput",
    "BatchSummary",
    "BatchError",
    "Mapper",
    "Progress",
    "ResultLog",
    "expand_inputs",
    "is_video",
    "count_frames",
    "frame_refs",
    "read_frame",
    "iter_frames",
    "zip_frames",
    "atomic_write",
    "write_png",
    "write_text",
    "remove_stale_temporaries",
    "run_batch",
    "serial_mapper",
    "resume_filter",
]

_ = (_decode_error, _one_line)  # used by chromaseg.cli

# The public objects live in chromaseg.batch (docs, doctests, pickles):
for _obj in (BatchError, FrameRef, Frame, FrameOutput, BatchSummary, Progress, ResultLog, expand_inputs, is_video,
             count_frames, frame_refs, read_frame, iter_frames, zip_frames, atomic_write, write_png, write_text, run_batch,
             remove_stale_temporaries,
             serial_mapper, resume_filter):
    _obj.__module__ = __name__
del _obj
