"""The analysis on Dask: a LocalCluster of 2 worker processes gives the single-process mode file,
also when a worker dies mid-run (Dask reruns its chunk; vfxmodal does not)."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from vfxmodal.analysis import extract_modes
from vfxmodal.io.plate import Plate

distributed = pytest.importorskip("distributed", reason="the dask extra (pip install 'vfxmodal[dask]')")


@pytest.fixture(scope="module")
def single(bar):
    scene, path = bar
    return extract_modes(Plate(path, fps=scene.fps), scene.mask.astype(np.float32), count=3)


@pytest.fixture(scope="module")
def client():
    from vfxmodal.distributed import dask_client

    with dask_client(workers=2) as c:
        yield c


def _same(a, b):
    assert [m.frequency for m in a.modeset.modes] == [m.frequency for m in b.modeset.modes]
    assert [m.damping for m in a.modeset.modes] == [m.damping for m in b.modeset.modes]
    for x, y in zip(a.modeset.modes, b.modeset.modes, strict=True):
        scale = np.abs(x.shape).max()
        assert np.abs(x.shape - y.shape).max() <= 1e-5 * scale  # measured: identical (0.0)


def test_two_workers_give_the_single_process_modes(bar, single, client):
    from vfxmodal.distributed import dask_runner

    scene, path = bar
    spread = extract_modes(
        Plate(path, fps=scene.fps), scene.mask.astype(np.float32), count=3, run_chunks=dask_runner(client)
    )
    assert np.array_equal(spread.bank.volume, single.bank.volume)  # bit for bit, whatever the chunking
    _same(spread, single)


def test_a_worker_killed_mid_run_does_not_change_the_result(bar, single, client):
    from vfxmodal.distributed import dask_runner

    scene, path = bar
    run = dask_runner(client)
    killed = []

    def chunks(job, ranges):
        for item in run(job, ranges):
            if not killed:  # the first chunk is back: kill a worker while the others compute
                victim = sorted(client.scheduler_info()["workers"])[0]
                pid = client.run(os.getpid, workers=[victim])[victim]
                os.kill(pid, signal.SIGKILL)  # lost mid-run: its nanny restarts it, Dask reruns its chunk
                killed.append(victim)
            yield item

    spread = extract_modes(Plate(path, fps=scene.fps), scene.mask.astype(np.float32), count=3, run_chunks=chunks)
    assert killed
    assert np.array_equal(spread.bank.volume, single.bank.volume)
    _same(spread, single)


def test_the_modes_command_runs_on_local_workers(bar, tmp_path):
    from vfxmodal.app.cli import main
    from vfxmodal.io.modefile import read_modes

    scene, path = bar
    out = tmp_path / "m.exr"
    args = ["-q", "modes", path, "--fps", "60", "--frames", "1-120", "--count", "2", "--dask-workers", "2"]
    args += ["-o", str(out)]
    assert main(args) == 0
    assert len(read_modes(out).modes) == 2


def test_a_shots_mode_bank_runs_on_the_cluster_with_the_same_bank(bar, client, tmp_path):
    """``render/prepare --workers/--scheduler``: the graph hands the cluster to mode_bank; the bank is
    the one this process computes, bit for bit, and its hash does not change."""
    import cv2

    from vfxmodal.distributed import dask_runner
    from vfxmodal.graph.kinds import Clip, FlowSpec
    from vfxmodal.testing import NodeHarness

    scene, path = bar
    mask = tmp_path / "mask.png"
    cv2.imwrite(str(mask), (scene.mask > 0.5).astype(np.uint8) * 255)
    spec = FlowSpec(Clip(path, scene.fps, 0, "srgb"), "phase", 0.03, "1-120", str(mask), None)
    here = NodeHarness("mode_bank", inputs={"flow": spec}, cache_dir=tmp_path / "a")
    there = NodeHarness("mode_bank", inputs={"flow": spec}, cache_dir=tmp_path / "b")
    run, used = dask_runner(client), []

    def chunks(job, ranges):
        used.extend(ranges)
        yield from run(job, ranges)

    there.graph.run_chunks = chunks
    assert there.hash() == here.hash()
    a, b = here.evaluate(), there.evaluate()
    assert used and sum(stop - start + 1 for start, stop in used) == 120
    assert np.array_equal(a.volume, b.volume) and np.array_equal(a.power, b.power)
