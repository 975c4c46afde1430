"""The plugin example of docs/plugins.md, node and unit test, runs as written."""

import os
import re
import subprocess
import sys
from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "plugins.md"


def test_the_documented_plugin_and_its_test_pass(tmp_path):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)
    files = {}
    for block in blocks:
        name = re.match(r"# studio_nodes/(\w+\.py)", block).group(1)
        files[name] = block
    assert set(files) == {"grade.py", "test_grade.py"}
    folder = tmp_path / "studio_nodes"
    folder.mkdir()
    for name, text in files.items():
        (folder / name).write_text(text)
    env = dict(os.environ, VFXMODAL_NODE_PATH=str(folder))
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(folder / "test_grade.py")],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert "3 passed" in run.stdout
    listed = subprocess.run([sys.executable, "-m", "vfxmodal", "nodes"], capture_output=True, text=True, env=env)
    assert "grade  (-> image, per frame)" in listed.stdout and "gain: float" in listed.stdout
