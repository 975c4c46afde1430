"""write: one EXR per frame, atomically, with the data layers and provenance in the header."""

import os
import stat

import numpy as np
import OpenEXR

from vfxmodal.graph.kinds import Image, WriteJob
from vfxmodal.testing import NodeHarness


def test_a_frame_is_written_with_its_layers(tmp_path):
    rgba = np.random.default_rng(0).random((6, 8, 4)).astype(np.float32)
    img = Image(rgba, {"forward.u": np.full((6, 8), 1.5, np.float32)})
    h = NodeHarness(
        "write", inputs={"image": img}, params={"path": "out/r.####.exr", "pixel": "float"}, folder=tmp_path
    )
    job = h.evaluate(1003)
    assert isinstance(job, WriteJob) and job.path == str(tmp_path / "out" / "r.1003.exr")
    job.run()
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(os.stat(job.path).st_mode) == 0o666 & ~umask  # readable by the farm, not private
    f = OpenEXR.File(job.path, separate_channels=True)
    ch = f.channels()
    assert np.array_equal(ch["R"].pixels, rgba[..., 0]) and np.all(ch["forward.u"].pixels == 1.5)
    assert f.header()["vfxmodal/frame"] == 1003 and f.header()["vfxmodal/node"] == "node"


def test_a_path_without_a_frame_pattern_or_into_a_file_is_refused(tmp_path):
    img = Image(np.zeros((2, 2, 4), np.float32))
    assert NodeHarness("write", inputs={"image": img}, params={"path": "r.exr"}, folder=tmp_path).problems() == [
        "node.path: expected a frame pattern like render.####.exr or render.%04d.exr, got "
        + repr(str(tmp_path / "r.exr"))
    ]
    (tmp_path / "afile").write_text("x")
    problems = NodeHarness(
        "write", inputs={"image": img}, params={"path": "afile/r.####.exr"}, folder=tmp_path
    ).problems()
    assert problems == [
        f"node.path: {tmp_path}/afile/r.####.exr: cannot write here: {tmp_path}/afile is a file, not a folder"
    ]
