"""chromaseg.parallel on a distributed.LocalCluster with two worker
processes: results equal the serial run, in order; the thread plugin; the
CLI's --scheduler."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import chromaseg
from chromaseg import batch, instrument, parallel
from chromaseg.batch import Frame, FrameRef
from chromaseg.cli import main
from chromaseg.cli.pipelines import InstrumentStep, SkyStep
from chromaseg.errors import InvalidInputError

distributed = pytest.importorskip("distributed")


def _scene(i: int) -> np.ndarray:
    img = np.zeros((60, 80, 3), np.uint8)
    img[:] = (170 + i, 60, 50)
    img[20:34, : 30 + 5 * i] = 120 + i
    return img


@pytest.fixture(scope="module")
def client():  # type: ignore[no-untyped-def]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, distributed.Client(cluster) as c:
        yield c


def _rows(out: Path) -> list[dict]:
    return [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]


def test_map_frames_equals_the_serial_run(client) -> None:  # type: ignore[no-untyped-def]
    step = InstrumentStep(instrument.DEFAULT)
    frames = [Frame(FrameRef(f"f{i}.png", 0, f"f{i}"), (_scene(i),)) for i in range(8)]
    serial = list(parallel.map_frames(step, frames, client=None))
    remote = list(parallel.map_frames(step, frames, client=client, window=3))
    assert len(remote) == 8
    for s, r, f in zip(serial, remote, frames):
        ref = instrument.segment(f.image)  # the library itself, not the step
        np.testing.assert_array_equal(r.images["mask"], ref.mask)
        np.testing.assert_array_equal(r.images["mask"], s.images["mask"])
        np.testing.assert_array_equal(r.images["overlay"], s.images["overlay"])
        assert {k: v for k, v in r.row.items() if k != "ms"} == {k: v for k, v in s.row.items() if k != "ms"}


def test_workers_read_files_and_errors_come_back_in_place(client, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    paths = []
    for i in range(4):
        paths.append(str(tmp_path / f"g{i}.png"))
        chromaseg.io.imwrite(paths[-1], _scene(i))
    Path(paths[2]).write_bytes(b"")  # unreadable on the worker
    out = list(parallel.map_frames(lambda f: int(f.image.sum()), paths, client=client))
    assert out[0] == int(_scene(0).sum()) and out[3] == int(_scene(3).sum())
    assert isinstance(out[2], chromaseg.ChromasegError)


def test_the_thread_plugin_sizes_each_workers_pool(client) -> None:  # type: ignore[no-untyped-def]
    list(parallel.map_frames(np.mean, [np.zeros(2)], client=client))
    sizes = client.run(chromaseg.get_num_threads)
    assert sorted(sizes.values()) == [1, 1]  # one thread per worker, not one per core
    list(parallel.map_frames(np.mean, [np.zeros(2)], client=client, threads=2))
    assert sorted(client.run(chromaseg.get_num_threads).values()) == [2, 2]
    list(parallel.map_frames(np.mean, [np.zeros(2)], client=client, threads=1))


def test_state_is_shipped_once_per_worker(client) -> None:  # type: ignore[no-untyped-def]
    # A model with a large database travels once: the scattered copy is on every worker.
    clf = chromaseg.sky.SkyClassifier(invariant=None, transform=None, q=256.0)
    rng = np.random.default_rng(3)
    img = np.zeros((64, 64, 3), np.uint8)
    img[:32] = (60, 110, 200)
    img[32:] = (90, 70, 40)
    img = np.clip(img + rng.integers(-8, 9, img.shape), 0, 255).astype(np.uint8)
    mask = np.zeros((64, 64), bool)
    mask[:32] = True
    clf.fit([img], [mask])
    step = SkyStep(clf, None, None)
    frames = [Frame(FrameRef(f"s{i}", 0, f"s{i}"), (np.roll(img, i, axis=1),)) for i in range(6)]
    it = parallel.map_frames(step, frames, client=client, window=2)
    remote = [next(it)]
    # While the batch runs, each worker holds exactly one copy of the step (with its model).
    held = client.run(lambda dask_worker: sum(type(v).__name__ == "SkyStep" for v in dask_worker.data.values()))
    assert sorted(held.values()) == [1, 1]
    remote.extend(it)
    for f, r in zip(frames, remote, strict=True):
        np.testing.assert_array_equal(r.images["sky"], clf.predict(f.image))


def test_cli_scheduler_equals_serial(client, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    d = tmp_path / "in"
    d.mkdir()
    for i in range(5):
        chromaseg.io.imwrite(d / f"f{i}.png", _scene(i))
    a, b = tmp_path / "serial", tmp_path / "dask"
    assert main(["instrument", str(d), "--output", str(a), "--quiet"]) == 0
    assert main(["instrument", str(d), "--output", str(b), "--quiet", "--scheduler", client.scheduler.address]) == 0
    strip = [{k: v for k, v in r.items() if k != "ms"} for r in _rows(a)]
    assert strip == [{k: v for k, v in r.items() if k != "ms"} for r in _rows(b)]
    for i in range(5):
        assert (a / f"f{i}_mask.png").read_bytes() == (b / f"f{i}_mask.png").read_bytes()
    assert main(["instrument", str(d), "--track", "--output", str(b), "--scheduler", client.scheduler.address]) == 2


def test_bad_arguments() -> None:
    with pytest.raises(InvalidInputError, match="window"):
        list(parallel.map_frames(np.mean, [], client=None, window=0))
    with pytest.raises(InvalidInputError, match="scheduler"):
        parallel.connect(12)
    with pytest.raises(parallel.ClusterError, match="cannot connect"):
        parallel.connect("tcp://127.0.0.1:9")


def test_frame_mapper_keeps_order_with_unreadable_frames(client, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    paths = []
    for i in range(3):
        paths.append(tmp_path / f"h{i}.png")
        chromaseg.io.imwrite(paths[-1], _scene(i))
    paths[1].write_bytes(b"junk")
    s = batch.run_batch(batch.iter_frames(paths, decode_images=False), InstrumentStep(instrument.DEFAULT),
                        tmp_path / "o", keep_going=True, mapper=parallel.frame_mapper(client))
    assert (s.processed, s.failed) == (2, 1) and "h1.png" in s.errors[0]
    assert [r["key"] for r in _rows(tmp_path / "o")] == ["h0", "h1", "h2"]
