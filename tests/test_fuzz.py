"""Property-based fuzzing of shot files and frame ranges: whatever is thrown at the loader, it answers
with a graph or one :class:`VfxmodalError`, never a traceback, within bounded time and memory.

A few hundred cases run in the suite; ``benchmarks/bench_fuzz.py`` runs 10,000+ (``VFXMODAL_FUZZ_EXAMPLES``).
"""

from __future__ import annotations

import copy
import json
import os
import time
import tracemalloc

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from vfxmodal.errors import VfxmodalError
from vfxmodal.graph.engine import available_ops, load_op
from vfxmodal.graph.shot import parse_frames

EXAMPLES = int(os.environ.get("VFXMODAL_FUZZ_EXAMPLES", "300"))
REPORT = os.environ.get("VFXMODAL_FUZZ_REPORT")
#: per case, generous for a 2-core CI machine; measured under 0.05 s and 3 MB
MAX_SECONDS, MAX_BYTES = 5.0, 64 * 2**20

GOOD = yaml.safe_load(
    """
vfxmodal: 1
shot: t
frames: 1001-1010
fps: 24
nodes:
  plate: {op: read, params: {path: plate.####.png, fps: 60}}
  modes: {op: modes, params: {path: modes.exr}}
  poke: {op: force_track, params: {kind: impulse, point: [10, 10], strength: 5, at: 1002}}
  sim: {op: simulate, inputs: {modes: modes, forces: [poke]}}
  warp: {op: warp, inputs: {image: plate, modes: modes, state: sim}}
  out: {op: write, inputs: {image: warp}, params: {path: out/t.####.exr}}
"""
)
OPS = sorted(available_ops())

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(["1001-1010", "plate.####.png", "modes.exr", "out/x.####.exr", "-1", "1e400", "${HOME}", ""]),
)
values = st.recursive(
    scalars, lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=6), c, max_size=3), max_leaves=10
)


@st.composite
def shots(draw) -> str:
    doc = copy.deepcopy(GOOD)
    for _ in range(draw(st.integers(1, 4))):
        move = draw(st.sampled_from(["top", "param", "input", "node", "drop", "op"]))
        nodes = doc.get("nodes") if isinstance(doc.get("nodes"), dict) else None
        if move == "top" or not nodes:
            doc[draw(st.sampled_from(["vfxmodal", "shot", "frames", "fps", "nodes", "extra"]))] = draw(values)
        elif move == "param":
            name = draw(st.sampled_from(sorted(nodes)))
            node = nodes[name] if isinstance(nodes[name], dict) else {}
            ntype = load_op(node["op"]) if node.get("op") in OPS else None
            keys = sorted(ntype.params) + ["enabled"] if ntype else ["x"]
            node.setdefault("params", {})
            if isinstance(node["params"], dict):
                node["params"][draw(st.sampled_from(keys))] = draw(values)
            nodes[name] = node
        elif move == "input":
            name = draw(st.sampled_from(sorted(nodes)))
            if isinstance(nodes[name], dict):
                nodes[name]["inputs"] = draw(
                    values
                    | st.dictionaries(
                        st.sampled_from(["image", "modes", "state", "plate", "forces"]),
                        st.sampled_from(sorted(nodes)) | values,
                        max_size=3,
                    )
                )
        elif move == "node":
            op = draw(st.sampled_from(OPS))
            params = {
                k: draw(values)
                for k in draw(st.lists(st.sampled_from(sorted(load_op(op).params) or ["x"]), max_size=3))
            }
            nodes[draw(st.text(min_size=1, max_size=6))] = {"op": op, "params": params}
        elif move == "drop":
            nodes.pop(draw(st.sampled_from(sorted(nodes))), None)
        else:
            name = draw(st.sampled_from(sorted(nodes)))
            nodes[name] = {
                "op": draw(st.sampled_from(OPS) | st.text(max_size=6)),
                **({k: v for k, v in nodes[name].items() if k != "op"} if isinstance(nodes[name], dict) else {}),
            }
    text = yaml.safe_dump(doc, sort_keys=False)
    if draw(st.booleans()) and draw(st.booleans()):  # raw damage: a character anywhere
        i = draw(st.integers(0, len(text)))
        text = (
            text[:i]
            + draw(
                st.sampled_from(["\t", ":", "[", "{", "&a", "*a", "'", '"', "\n  ", "%", "!!python/object:os.system"])
            )
            + text[i:]
        )
    return text


def _bounded(fn):
    """Run fn, return (seconds, peak bytes); an exception that is not a VfxmodalError fails the test."""
    tracemalloc.start()
    start = time.perf_counter()
    try:
        fn()
    except VfxmodalError as exc:
        assert str(exc).strip() and "Traceback" not in str(exc)
    finally:
        seconds = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert seconds < MAX_SECONDS and peak < MAX_BYTES, (seconds, peak)
    if REPORT:
        with open(REPORT, "a") as f:
            f.write(json.dumps([seconds, peak]) + "\n")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    from staging import stage_files

    from vfxmodal.graph.fingerprint import code_fingerprint

    for op in OPS:  # imports and code fingerprints happen once per process, not per case
        code_fingerprint(type(load_op(op)).__module__)
    return stage_files(tmp_path_factory.mktemp("fuzz"), size=(48, 32))


SETTINGS = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    database=None,
)


@SETTINGS
@given(text=shots())
def test_any_shot_file_gives_a_graph_or_one_clear_error(folder, text):
    from vfxmodal.graph.shot import load_shot

    shot = folder / "fuzz.yaml"
    shot.write_text(text)

    def load():
        graph = load_shot(shot, cache_dir=folder / "cache")
        for name in graph.nodes:  # hashing needs no computation and must always work
            graph.hash(name, graph.shot.frames[0])

    _bounded(load)
    assert not (folder / "out").exists()  # validation writes nothing


@SETTINGS
@given(
    text=st.text(alphabet="0123456789-x:,#@ ", max_size=24)
    | st.builds(lambda a, b: f"{a}-{b}", st.integers(-(10**9), 10**9), st.integers(-(10**9), 10**9))
)
# found 2026-12-22: fileseq listed the staggered range's 329001 frames before it was refused (34 s, 74 MB)
@example(text="7,329000-0:5000")
def test_any_frame_range_gives_frames_or_one_clear_error(text):
    def parse():
        frames = parse_frames(text)
        assert frames and all(isinstance(f, int) for f in frames)

    _bounded(parse)
