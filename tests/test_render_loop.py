"""The render loop: any exception in one frame fails that frame only, named by shot, node and frame;
the failed frames come back as a range to re-run; a traceback only with --debug."""

import subprocess
import sys

from staging import stage_files

PLUGIN = """
from vfxmodal.graph import Input, NodeType

class Flaky(NodeType):
    op = "flaky"
    inputs = {"image": Input("image")}
    output = "image"
    per_frame = True

    def compute(self, ctx):
        if ctx.frame in (1004, 1005, 1008):
            raise KeyError("layer 'beauty'")  # a bug in a studio's node
        return ctx.input("image")

NODE = Flaky
"""

SHOT = """\
vfxmodal: 1
shot: flaky
frames: 1001-1010
fps: 24
nodes:
  plate: {op: read, params: {path: plate.####.png, fps: 60}}
  img: {op: frame, inputs: {plate: plate}}
  bad: {op: flaky, inputs: {image: img}}
  out: {op: write, inputs: {image: bad}, params: {path: out/f.####.exr}}
"""


def _render(folder, *extra):
    env = {"VFXMODAL_NODE_PATH": str(folder / "plugins"), "PATH": "/usr/bin:/bin"}
    cmd = [sys.executable, "-m", "vfxmodal", *extra, "render", str(folder / "f.yaml"), "--cache", str(folder / "c")]
    return subprocess.run(cmd, capture_output=True, text=True, env=env)


def test_a_bug_in_one_frame_fails_that_frame_only(tmp_path):
    folder = stage_files(tmp_path)
    (folder / "plugins").mkdir()
    (folder / "plugins" / "flaky.py").write_text(PLUGIN)
    (folder / "f.yaml").write_text(SHOT)
    res = _render(folder)
    assert res.returncode == 1, res.stderr
    written = sorted(p.name for p in (folder / "out").iterdir())
    assert written == [f"f.{f}.exr" for f in (1001, 1002, 1003, 1006, 1007, 1009, 1010)]
    assert (
        "frame 1004 (4/10): FAILED: f.yaml: bad (flaky): frame 1004: internal error: KeyError: \"layer 'beauty'\""
        in res.stderr
    )
    assert "3 frame(s) failed: 1004-1005,1008; re-run with --frames 1004-1005,1008" in res.stderr
    assert "Traceback" not in res.stderr
    debug = _render(folder, "--debug")
    assert debug.returncode == 1 and debug.stderr.count("Traceback") == 3 and 'raise KeyError("layer' in debug.stderr
