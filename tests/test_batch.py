"""The batch layer: sources (files, globs, folders, videos), resume,
keep-going, interruption, a full disk, atomic outputs, progress."""

from __future__ import annotations

import errno
import io as pyio
import json
import os
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

import chromaseg
from chromaseg import batch
from chromaseg.batch import BatchError, Frame, FrameOutput, Progress, expand_inputs, iter_frames, run_batch
from chromaseg.cli import main
from chromaseg.errors import InvalidInputError
from chromaseg.io import imread, imwrite


def _frames(n: int, shape: tuple[int, int] = (48, 64), seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, (*shape, 3)).astype(np.uint8) for _ in range(n)]


def _write_video(path: Path, frames: list[np.ndarray]) -> Path:
    """A lossless video (PNG codec in QuickTime) written with PyAV."""
    av = pytest.importorskip("av")
    h, w = frames[0].shape[:2]
    with av.open(str(path), "w") as c:
        s = c.add_stream("png", rate=Fraction(10))
        s.width, s.height, s.pix_fmt = w, h, "rgb24"
        for f in frames:
            for p in s.encode(av.VideoFrame.from_ndarray(f, format="rgb24")):
                c.mux(p)
        for p in s.encode():
            c.mux(p)
    return path


def _folder(tmp_path: Path, n: int = 4) -> tuple[Path, list[np.ndarray]]:
    d = tmp_path / "in"
    d.mkdir()
    imgs = _frames(n)
    for i, im in enumerate(imgs):
        imwrite(d / f"f{i}.png", im)
    return d, imgs


def _mean_step(frame: Frame) -> FrameOutput:
    img = frame.image
    return FrameOutput(images={"bright": img.mean(axis=2) > 127}, row={"mean": round(float(img.mean()), 6)})


def _rows(out: Path) -> list[dict]:
    return [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]


# --------------------------------------------------------------------------- sources


def test_expand_files_globs_folders(tmp_path: Path) -> None:
    d, _ = _folder(tmp_path, 3)
    (d / "notes.txt").write_text("x")
    sub = d / "sub"
    sub.mkdir()
    imwrite(sub / "g.png", np.zeros((2, 2), np.uint8))
    assert [p.name for p in expand_inputs([d])] == ["f0.png", "f1.png", "f2.png"]
    assert [p.name for p in expand_inputs([d], recursive=True)] == ["f0.png", "f1.png", "f2.png", "g.png"]
    assert [p.name for p in expand_inputs([str(d / "f[12].png")])] == ["f1.png", "f2.png"]
    # explicit order kept, duplicates once
    assert [p.name for p in expand_inputs([d / "f2.png", d / "f0.png", d / "f2.png"])] == ["f2.png", "f0.png"]
    for bad in ([], [tmp_path / "gone.png"], [str(tmp_path / "*.jpg")], [sub / "nothing"]):
        with pytest.raises(InvalidInputError):
            expand_inputs(bad)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InvalidInputError, match="holds no image"):
        expand_inputs([empty])


def test_same_stem_in_two_folders_is_rejected(tmp_path: Path) -> None:
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        imwrite(tmp_path / sub / "x.png", np.zeros((2, 2), np.uint8))
    with pytest.raises(InvalidInputError, match="same name"):
        batch.frame_refs([tmp_path / "a" / "x.png", tmp_path / "b" / "x.png"])
    with pytest.raises(InvalidInputError, match="same name"):
        list(iter_frames([tmp_path / "a" / "x.png", tmp_path / "b" / "x.png"]))


@pytest.mark.parametrize("prefetch", [0, 1, 3])
def test_iter_frames_images_and_errors_in_order(tmp_path: Path, prefetch: int) -> None:
    d, imgs = _folder(tmp_path, 3)
    (d / "f1.png").write_bytes(b"\x89PNG\r\n\x1a\ncorrupt")
    got = list(iter_frames(expand_inputs([d]), prefetch=prefetch))
    assert [f.key for f in got] == ["f0", "f1", "f2"]
    np.testing.assert_array_equal(got[0].image, imgs[0])
    np.testing.assert_array_equal(got[2].image, imgs[2])
    assert got[1].images == () and got[1].error is not None and "f1.png" in got[1].error
    with pytest.raises(InvalidInputError, match="no image"):
        _ = got[1].image


def test_iter_frames_rejects_bad_prefetch() -> None:
    for bad in (-1, 65, 1.5, True):
        with pytest.raises(InvalidInputError, match="prefetch"):
            iter_frames([], prefetch=bad)  # type: ignore[arg-type]


def test_video_frames_are_decoded_exactly(tmp_path: Path) -> None:
    frames = _frames(6, (36, 52))
    v = _write_video(tmp_path / "clip.mov", frames)
    assert batch.is_video(v) and batch.frame_refs([v]) is None
    assert batch.count_frames([v, tmp_path / "x.png"]) == 7  # the container's count + one image
    got = list(iter_frames([v]))
    assert [f.key for f in got] == [f"clip_{i:06d}" for i in range(6)]
    assert [f.ref.index for f in got] == list(range(6))
    assert [f.ref.time for f in got] == pytest.approx([i / 10 for i in range(6)])  # written at 10 frames/s
    for f, ref in zip(got, frames):
        np.testing.assert_array_equal(f.image, ref)


def test_corrupt_video_frame_is_an_error_item_and_the_rest_decode(tmp_path: Path) -> None:
    frames = _frames(8)
    v = _write_video(tmp_path / "clip.mov", frames)
    data = bytearray(v.read_bytes())
    mid = len(data) // 2
    for i in range(mid, mid + 400):
        data[i] ^= 0x5A
    bad = tmp_path / "bad.mov"
    bad.write_bytes(bytes(data))
    got = list(iter_frames([bad]))
    errors = [f for f in got if f.error is not None]
    ok = [f for f in got if f.error is None]
    assert len(got) == 8 and 1 <= len(errors) <= 3
    assert all("bad.mov: frame" in f.error for f in errors)  # type: ignore[operator]
    for f in ok:  # the intact frames are the written ones
        np.testing.assert_array_equal(f.image, frames[f.ref.index])


def test_unreadable_video_file(tmp_path: Path) -> None:
    pytest.importorskip("av")
    bad = tmp_path / "junk.mp4"
    bad.write_bytes(b"garbage" * 10)
    (f,) = list(iter_frames([bad]))
    assert f.key == "junk_000000" and "junk.mp4: not a readable video" in (f.error or "")


# --------------------------------------------------------------------------- run_batch


def test_run_batch_writes_outputs_and_rows(tmp_path: Path) -> None:
    d, imgs = _folder(tmp_path)
    out = tmp_path / "out"
    s = run_batch(iter_frames(expand_inputs([d])), _mean_step, out)
    assert (s.processed, s.skipped, s.failed, s.interrupted) == (4, 0, 0, False)
    rows = _rows(out)
    assert [r["key"] for r in rows] == ["f0", "f1", "f2", "f3"]
    for r, im in zip(rows, imgs):
        assert r["mean"] == round(float(im.mean()), 6)
        np.testing.assert_array_equal(imread(out / f"{r['key']}_bright.png", mode="unchanged") == 255,
                                      im.mean(axis=2) > 127)
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary left


def test_interrupt_then_resume_equals_one_run(tmp_path: Path) -> None:
    d, _ = _folder(tmp_path, 5)
    paths = expand_inputs([d])
    seen: list[str] = []

    def interrupted(frame: Frame) -> FrameOutput:
        if frame.key == "f2":
            raise KeyboardInterrupt
        seen.append(frame.key)
        return _mean_step(frame)

    out = tmp_path / "out"
    s = run_batch(iter_frames(paths), interrupted, out)
    assert s.interrupted and s.processed == 2 and [r["key"] for r in _rows(out)] == ["f0", "f1"]
    assert not (out / "f2_bright.png").exists()
    decoded: list[str] = []

    def counting(frame: Frame) -> FrameOutput:
        decoded.append(frame.key)
        return _mean_step(frame)

    s2 = run_batch(iter_frames(paths, skip=batch.resume_filter(out)), counting, out, resume=True)
    assert (s2.processed, s2.skipped) == (3, 2) and decoded == ["f2", "f3", "f4"]
    ref = tmp_path / "ref"
    run_batch(iter_frames(paths), _mean_step, ref)
    assert _rows(out) == _rows(ref)
    for k in range(5):
        assert (out / f"f{k}_bright.png").read_bytes() == (ref / f"f{k}_bright.png").read_bytes()


def test_resume_drops_a_cut_last_line(tmp_path: Path) -> None:
    d, _ = _folder(tmp_path, 3)
    out = tmp_path / "out"
    run_batch(iter_frames(expand_inputs([d])), _mean_step, out)
    text = (out / "results.jsonl").read_text().splitlines()
    (out / "results.jsonl").write_text(text[0] + "\n" + text[1][: len(text[1]) // 2])  # a crash mid-row
    s = run_batch(iter_frames(expand_inputs([d])), _mean_step, out, resume=True)
    assert (s.skipped, s.processed) == (1, 2)
    assert [r["key"] for r in _rows(out)] == ["f0", "f1", "f2"]


def test_without_resume_the_log_starts_anew(tmp_path: Path) -> None:
    d, _ = _folder(tmp_path, 2)
    out = tmp_path / "out"
    run_batch(iter_frames(expand_inputs([d])), _mean_step, out)
    run_batch(iter_frames(expand_inputs([d])), _mean_step, out)
    assert len(_rows(out)) == 2


def test_unreadable_frame_stops_without_keep_going(tmp_path: Path) -> None:
    d, _ = _folder(tmp_path, 4)
    (d / "f2.png").write_bytes(b"")
    out = tmp_path / "out"
    with pytest.raises(BatchError) as e:
        run_batch(iter_frames(expand_inputs([d])), _mean_step, out)
    assert "f2.png" in str(e.value) and "\n" not in str(e.value)
    rows = _rows(out)
    assert [r["key"] for r in rows] == ["f0", "f1", "f2"] and "error" in rows[2]
    assert not (out / "f3_bright.png").exists()


def test_keep_going_skips_and_resume_retries(tmp_path: Path) -> None:
    d, imgs = _folder(tmp_path, 4)
    good = (d / "f2.png").read_bytes()
    (d / "f2.png").write_bytes(b"\x89PNG\r\n\x1a\nbroken")
    out = tmp_path / "out"
    s = run_batch(iter_frames(expand_inputs([d])), _mean_step, out, keep_going=True)
    assert (s.processed, s.failed) == (3, 1) and "f2.png" in s.errors[0]
    assert not (out / "f2_bright.png").exists() and (out / "f3_bright.png").exists()
    (d / "f2.png").write_bytes(good)  # the file is repaired: resume does only it
    s2 = run_batch(iter_frames(expand_inputs([d]), skip=batch.resume_filter(out)), _mean_step, out, resume=True)
    assert (s2.processed, s2.skipped, s2.failed) == (1, 3, 0)
    assert [r["key"] for r in _rows(out) if "error" not in r] == ["f0", "f1", "f3", "f2"]


def test_rejected_frame_is_logged(tmp_path: Path) -> None:
    d, _ = _folder(tmp_path, 3)

    def picky(frame: Frame) -> FrameOutput:
        if frame.key == "f1":
            raise InvalidInputError("image: too dull")
        return _mean_step(frame)

    s = run_batch(iter_frames(expand_inputs([d])), picky, tmp_path / "o", keep_going=True)
    assert s.failed == 1 and s.errors[0].endswith("f1.png: image: too dull")


def test_full_disk_leaves_no_partial_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    d, _ = _folder(tmp_path, 4)
    real = chromaseg.io.imwrite
    calls = {"n": 0}

    def filling(path, image) -> None:  # type: ignore[no-untyped-def]
        calls["n"] += 1
        if calls["n"] == 3:
            with open(path, "wb") as f:
                f.write(b"\x89PNG partial")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        real(path, image)

    monkeypatch.setattr(chromaseg.io, "imwrite", filling)
    out = tmp_path / "out"
    with pytest.raises(BatchError) as e:
        run_batch(iter_frames(expand_inputs([d])), _mean_step, out)
    assert "No space left on device" in str(e.value) and "f2_bright.png" in str(e.value)
    names = sorted(p.name for p in out.iterdir())
    assert names == ["f0_bright.png", "f1_bright.png", "results.jsonl"]  # nothing partial, no temporary
    assert [r["key"] for r in _rows(out)] == ["f0", "f1"]
    monkeypatch.setattr(chromaseg.io, "imwrite", real)
    s = run_batch(iter_frames(expand_inputs([d])), _mean_step, out, resume=True)
    assert (s.skipped, s.processed) == (2, 2)


def test_output_that_is_a_file(tmp_path: Path) -> None:
    f = tmp_path / "x"
    f.write_text("keep")
    with pytest.raises(BatchError, match="not a folder"):
        run_batch([], _mean_step, f)
    assert f.read_text() == "keep"


def test_atomic_write_keeps_the_old_content_on_failure(tmp_path: Path) -> None:
    p = tmp_path / "a.txt"
    p.write_text("old")
    with pytest.raises(RuntimeError):
        with batch.atomic_write(p) as tmp:
            tmp.write_text("half")
            raise RuntimeError("stop")
    assert p.read_text() == "old" and os.listdir(tmp_path) == ["a.txt"]


# --------------------------------------------------------------------------- progress


def test_progress_text_rate_and_eta(monkeypatch: pytest.MonkeyPatch) -> None:
    clock = iter([100.0, 104.0, 104.0])
    monkeypatch.setattr(batch._output.time, "perf_counter", lambda: next(clock))
    p = Progress(10, stream=pyio.StringIO(), label="x")
    p.done = 2
    # 2 frames in 4 s: 0.5 frames/s, 8 left: 16 s
    assert p.text() == "x: [####--------------------] 2/10  20% 0.5 frames/s ETA 00:16"


def test_progress_is_drawn_only_on_a_terminal() -> None:
    class Tty(pyio.StringIO):
        def isatty(self) -> bool:
            return True

    plain, tty = pyio.StringIO(), Tty()
    for stream in (plain, tty):
        p = Progress(3, stream=stream)
        p.update(3)
        p.close()
    assert plain.getvalue() == "" and "3/3" in tty.getvalue() and "frames/s" in tty.getvalue()


# --------------------------------------------------------------------------- the commands on the batch layer


def test_cli_instrument_on_a_video_and_resume(tmp_path: Path) -> None:
    frames = []
    for i in range(4):
        img = np.zeros((60, 80, 3), np.uint8)
        img[:] = (180, 60, 50)
        img[20:32, : 40 + 4 * i] = 128
        frames.append(img)
    v = _write_video(tmp_path / "op.mov", frames)
    out = tmp_path / "o"
    assert main(["instrument", str(v), "--output", str(out), "--quiet"]) == 0
    rows = _rows(out)
    assert [r["key"] for r in rows] == [f"op_{i:06d}" for i in range(4)] and [r["frame"] for r in rows] == [0, 1, 2, 3]
    assert [r["time"] for r in rows] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    ref = chromaseg.instrument.segment(frames[3])
    np.testing.assert_array_equal(imread(out / "op_000003_mask.png", mode="unchanged") == 255, ref.mask)
    assert main(["instrument", str(v), "--output", str(out), "--resume"]) == 0
    assert len(_rows(out)) == 4


def test_cli_keep_going_exit_status(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d, _ = _folder(tmp_path, 3)
    (d / "f1.png").write_bytes(b"")
    assert main(["instrument", str(d), "--output", str(tmp_path / "a"), "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "f1.png" in err[0]
    assert main(["instrument", str(d), "--output", str(tmp_path / "b"), "--quiet", "--keep-going"]) == 0
    captured = capsys.readouterr()
    assert "2 frame(s) processed, 1 failed" in captured.out


def test_cli_fuse_pairs_from_folders(tmp_path: Path) -> None:
    prim, sec = tmp_path / "p", tmp_path / "s"
    prim.mkdir()
    sec.mkdir()
    base = _frames(3, (40, 48), seed=5)
    for i, b in enumerate(base):
        imwrite(sec / f"s{i}.png", b)
        bright = np.clip(b.astype(np.int32) * 3, 0, 255).astype(np.uint8)
        imwrite(prim / f"p{i}.png", bright)
    out = tmp_path / "o"
    assert main(["fuse", "--primary", str(prim), "--secondary", str(sec), "--output", str(out), "--quiet"]) == 0
    rows = _rows(out)
    assert [r["key"] for r in rows] == ["p0", "p1", "p2"]
    ref = chromaseg.exposure.ExposureFuser().process(imread(prim / "p1.png"), imread(sec / "s1.png"))
    np.testing.assert_array_equal(imread(out / "p1_fused.png"), ref.image)
    imwrite(sec / "s3.png", base[0])
    assert main(["fuse", "--primary", str(prim), "--secondary", str(sec), "--output", str(out)]) == 2


@pytest.mark.parametrize("module", ["chromaseg.batch", "chromaseg.parallel"])
def test_docstring_examples(module: str) -> None:
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(module), optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


def test_ctrl_c_in_a_real_process_then_resume(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import time

    d = tmp_path / "in"
    d.mkdir()
    base = np.zeros((240, 320, 3), np.uint8)
    base[:] = (180, 60, 50)
    base[80:120, :200] = 128
    n = 300
    for i in range(n):
        imwrite(d / f"f{i:03d}.png", np.roll(base, i % 9, axis=0))
    out = tmp_path / "out"
    log = out / "results.jsonl"
    p = subprocess.Popen([sys.executable, "-m", "chromaseg.cli", "instrument", str(d), "--output", str(out),
                          "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not log.exists() or len(log.read_text().splitlines()) < 3):
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    rows = _rows(out)
    assert 3 <= len(rows) < n, "the batch ended before the signal: make it longer"
    assert p.returncode == 130 and "Traceback" not in stderr and "--resume" in stderr
    names = {q.name for q in out.iterdir()}
    assert not [x for x in names if x.startswith(".")]  # no temporary file left
    done = {r["key"] for r in rows}
    assert all(f"{k}_mask.png" in names and f"{k}_overlay.png" in names for k in done)
    assert main(["instrument", str(d), "--output", str(out), "--quiet", "--resume"]) == 0
    rows = _rows(out)
    assert sorted(r["key"] for r in rows) == [f"f{i:03d}" for i in range(n)]


def test_optional_packages_are_imported_only_when_used() -> None:
    import subprocess
    import sys

    code = ("import sys, chromaseg, chromaseg.batch, chromaseg.parallel, chromaseg.cli; "
            "print(sorted(m for m in ('av', 'dask', 'distributed', 'skimage', 'tqdm') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r


def test_progress_bar_in_a_real_terminal(tmp_path: Path) -> None:
    import pty
    import subprocess
    import sys

    d, _ = _folder(tmp_path, 3)
    master, slave = pty.openpty()
    try:
        r = subprocess.run([sys.executable, "-m", "chromaseg.cli", "instrument", str(d), "--output",
                            str(tmp_path / "o"), "--quiet"], stdout=subprocess.PIPE, stderr=slave, timeout=120)
        os.close(slave)
        slave = -1
        chunks = []
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:
                break
            if not data:
                break
            chunks.append(data)
        bar = b"".join(chunks).decode(errors="replace")
    finally:
        os.close(master)
        if slave >= 0:
            os.close(slave)
    assert r.returncode == 0
    assert "chromaseg instrument: [" in bar and "3/3 100%" in bar and "frames/s ETA" in bar
    assert b"frames/s ETA" not in r.stdout  # the bar goes to the terminal only


def test_cli_fuse_on_two_videos(tmp_path: Path) -> None:
    base = _frames(3, (40, 48), seed=9)
    bright = [np.clip(b.astype(np.int32) * 3, 0, 255).astype(np.uint8) for b in base]
    a = _write_video(tmp_path / "cam0.mov", bright)
    b = _write_video(tmp_path / "cam1.mov", base)
    out = tmp_path / "o"
    assert main(["fuse", "--primary", str(a), "--secondary", str(b), "--output", str(out), "--quiet"]) == 0
    rows = _rows(out)
    assert [r["key"] for r in rows] == ["cam0_000000", "cam0_000001", "cam0_000002"]
    ref = chromaseg.exposure.ExposureFuser().process(bright[2], base[2])
    np.testing.assert_array_equal(imread(out / "cam0_000002_fused.png"), ref.image)


def test_stale_temporaries_are_removed_and_outputs_never_read_back(tmp_path: Path) -> None:
    d, _ = _folder(tmp_path, 2)
    out = d / "out"  # inside the input folder
    assert main(["instrument", str(d), "--output", str(out), "--quiet", "--recursive"]) == 0
    stale = out / f".f0_mask.png.{os.getpid()}.1234.tmp.png"  # a killed run's temporary
    stale.write_bytes(b"half")
    keep = out / ".notes.tmp"
    keep.write_text("mine")
    assert main(["instrument", str(d), "--output", str(out), "--quiet", "--recursive", "--resume"]) == 0
    assert not stale.exists() and keep.exists()
    assert [r["key"] for r in _rows(out)] == ["f0", "f1"]  # its own outputs were not taken as inputs
    assert batch.remove_stale_temporaries(out) == 0
