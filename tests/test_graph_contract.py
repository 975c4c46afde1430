"""The graph's contract: every input of a node moves its hash, nothing else does; kinds are checked;
the code that computed a value is part of its key."""

import shutil
import textwrap

import cv2
import numpy as np
import pytest

from vfxmodal.errors import ParameterError
from vfxmodal.graph import REQUIRED, GraphError, NodeError, available_ops, fingerprint, load_op
from vfxmodal.graph import engine as graph
from vfxmodal.io.plate import Clip
from vfxmodal.testing import NodeHarness
from vfxmodal.values import Facts

#: required parameters of the built-ins, as a shot file would give them (files from `staged`)
REQUIRED_PARAMS = {
    "read": {"path": "plate.####.png"},
    "modes": {"path": "modes.exr"},
    "attach": {"element": "robot.png"},
    "write": {"path": "out/r.####.exr"},
}
CANDIDATES = {
    "float": [0.37, 0.5, 2.0, 7.0],
    "int": [2, 3, 1002, 9],
    "str": ["5", "1-5", "abc", "srgb"],
    "vec2": [[1.0, 2.0], [3.0, -1.0]],
    "points": [[[1.0, 2.0]], [[5.0, 6.0], [7.0, 8.0]]],
    "floats": [0.5, [0.25, 0.75]],
    "frames": [[1002], [1003, 1005]],
    "frequencies": [5, [3, 7.5], "2-4"],
    "path": ["plate/plate.####.png", "hand_matte.png", "track.csv"],
}


def _nudged(decl, default):
    if decl.type == "bool":
        return [not default]
    if decl.type == "choice":
        return [c for c in decl.choices if c != default][:1]
    out = []
    for value in CANDIDATES[decl.type]:
        try:
            if decl.coerce(value) != default:
                out.append(value)
        except ParameterError:
            continue
    return out[:1]


def _harness(op, staged, params=None, **kw):
    base = dict(REQUIRED_PARAMS.get(op, {}))
    base.update(params or {})
    inputs = {name: f"stand-in for {name}" for name in load_op(op).inputs}
    return NodeHarness(op, inputs=inputs, params=base, folder=staged, **kw)


@pytest.mark.parametrize("op", sorted(available_ops()))
def test_every_parameter_moves_the_hash_and_nothing_else_does(op, staged):
    node = load_op(op)
    base = _harness(op, staged)
    h0 = base.hash(1001)
    assert _harness(op, staged).hash(1001) == h0  # deterministic
    nudged = 0
    for name, decl in node.params.items():
        default = base.node.params[name]
        for value in _nudged(decl, default):
            h = _harness(op, staged, {name: value}).hash(1001)
            assert h != h0, f"{op}.{name} = {value!r} does not change the hash"
            nudged += 1
    assert nudged == len(node.params)  # every parameter was nudged
    if node.inputs:  # a different upstream value moves it too
        first = next(iter(node.inputs))
        other = dict(base.graph.nodes[f"{first}_0"].params, token="another")
        base.graph.nodes[f"{first}_0"].params = other
        base.graph._hashes.clear()
        assert base.hash(1001) != h0
    if node.reads_shot:
        assert _harness(op, staged, fps=25).hash(1001) != h0
    per_frame = node.per_frame and node.reads_frame(base.node.params, 1001) is not None
    assert (base.hash(1002) != base.hash(1001)) == per_frame


def test_a_file_edit_moves_the_hash_of_the_node_reading_it_in_every_path_form(staged):
    forms = ["plate.####.png", "plate.%04d.png", "plate.1001.png", "plate.@@@@.png"]
    before = {f: _harness("read", staged, {"path": f}).hash(1001) for f in forms}
    (staged / "plate.1007.png").write_bytes((staged / "plate.1008.png").read_bytes() + b"\0")
    after = {f: _harness("read", staged, {"path": f}).hash(1001) for f in forms}
    assert all(before[f] != after[f] for f in forms)
    # the unrelated mode file changing does not move the plate's hash
    again = _harness("read", staged, {"path": forms[0]}).hash(1001)
    shutil.copy(staged / "modes.exr", staged / "modes2.exr")
    (staged / "modes.exr").write_bytes((staged / "modes2.exr").read_bytes())
    assert _harness("read", staged, {"path": forms[0]}).hash(1001) == again


def test_the_code_of_a_node_is_in_its_hash(staged, tmp_path, monkeypatch):
    folder = tmp_path / "plugins"
    folder.mkdir()
    source = textwrap.dedent(
        """
        from vfxmodal.graph import Input, NodeType, Param

        class Gain(NodeType):
            op = "gain"
            inputs = {"image": Input("image")}
            params = {"k": Param("float", 2.0)}
            output = "image"
            per_frame = True

            def compute(self, ctx):
                img = ctx.input("image")
                return type(img)(img.rgba * ctx.value("k"), dict(img.layers))

        NODE = Gain
        """
    )
    (folder / "gain.py").write_text(source)
    monkeypatch.setenv("VFXMODAL_NODE_PATH", str(folder))
    monkeypatch.setattr(graph, "_LOADED", {})
    fingerprint.clear()
    h1 = _harness("gain", staged).hash(1001)
    (folder / "gain.py").write_text(source.replace("* ctx.value", "* 1.0 * ctx.value"))  # a "bug fix"
    monkeypatch.setattr(graph, "_LOADED", {})
    fingerprint.clear()
    assert _harness("gain", staged).hash(1001) != h1
    fingerprint.clear()


def test_code_fingerprints_cover_the_library_and_not_the_app():
    from vfxmodal.graph.fingerprint import _closure

    files = {p.rsplit("/", 1)[-1] for p in _closure("vfxmodal.nodes.mode_bank")}
    assert {"flow.py", "spectra.py", "pyramid.py", "extract.py", "peaks.py", "plate.py", "analysis.py"} <= files
    assert {"values.py", "mask.py", "volume.py"} <= files
    assert not files & {"cli.py", "demo.py", "report.py", "testing.py", "engine.py", "cache.py", "synthesis.py"}


def test_a_plugin_taking_a_value_type_from_the_registry_depends_on_the_values(tmp_path):
    from vfxmodal.graph.fingerprint import _closure

    plugin = tmp_path / "tint.py"
    plugin.write_text("from vfxmodal.graph.kinds import Image\nfrom vfxmodal.graph import NodeType\n")
    files = {p.rsplit("/", 1)[-1] for p in _closure("vfxmodal_plugin_tint", str(plugin))}
    assert files == {"tint.py", "values.py", "errors.py"}  # the kinds registry and the engine are not


def _bank_hash(staged, monkeypatch, edited: str | None = None) -> str:
    """The mode bank's hash with the file ending in ``edited`` changed by a comment (as an edit would)."""
    from pathlib import Path

    def read(path: str) -> bytes:
        return Path(path).read_bytes() + (b"\n# an edit\n" if edited and path.endswith(edited) else b"")

    monkeypatch.setattr(fingerprint, "_read", read)
    fingerprint.clear()
    try:
        return _harness("mode_bank", staged).hash(1001)
    finally:
        fingerprint.clear()


@pytest.mark.parametrize(
    "edited",
    [
        "vfxmodal/math/synthesis.py",
        "vfxmodal/io/exr.py",
        "vfxmodal/graph/engine.py",
        "vfxmodal/graph/cache.py",
        "vfxmodal/app/cli.py",
        "vfxmodal/app/viewer.py",
        "vfxmodal/__init__.py",
    ],
)
def test_a_cached_bank_outlives_edits_to_code_it_does_not_run(edited, staged, monkeypatch):
    assert _bank_hash(staged, monkeypatch, edited) == _bank_hash(staged, monkeypatch)


@pytest.mark.parametrize(
    "edited",
    [
        "vfxmodal/math/flow.py",
        "vfxmodal/math/pyramid.py",
        "vfxmodal/math/spectra.py",
        "vfxmodal/analysis.py",
        "vfxmodal/io/plate.py",
        "vfxmodal/values.py",
        "nodes/mode_bank.py",
    ],
)
def test_an_edit_to_code_the_bank_runs_invalidates_it(edited, staged, monkeypatch):
    assert _bank_hash(staged, monkeypatch, edited) != _bank_hash(staged, monkeypatch)


def test_a_release_alone_invalidates_nothing_a_node_version_does(staged, monkeypatch):
    import vfxmodal

    before = _bank_hash(staged, monkeypatch)
    monkeypatch.setattr(vfxmodal, "__version__", "99.0.0")
    assert _bank_hash(staged, monkeypatch) == before
    monkeypatch.setattr(type(load_op("mode_bank")), "version", load_op("mode_bank").version + 1)
    assert _bank_hash(staged, monkeypatch) != before


def test_an_output_of_the_wrong_kind_is_an_error_naming_the_node(tmp_path, monkeypatch):
    (tmp_path / "liar.py").write_text(
        "from vfxmodal.graph import NodeType\n"
        "class Liar(NodeType):\n    op = 'liar'\n    output = 'image'\n"
        "    def compute(self, ctx):\n        return 'a string'\nNODE = Liar\n"
    )
    monkeypatch.setenv("VFXMODAL_NODE_PATH", str(tmp_path))
    monkeypatch.setattr(graph, "_LOADED", {})
    with pytest.raises(NodeError, match=r"test: node \(liar\): returned str, but its output kind 'image' is Image"):
        NodeHarness("liar").evaluate()


def test_facts_are_typed_and_an_untyped_answer_is_refused_naming_the_node(tmp_path, monkeypatch):
    clip = Clip(str(tmp_path / "p.####.png"), 30, 0, "sRGB")
    for i in range(1, 4):
        cv2.imwrite(str(tmp_path / f"p.{i:04d}.png"), np.zeros((6, 8, 3), np.uint8))
    facts = NodeHarness("flow", inputs={"plate": clip}, params={"plate_frames": "2-3"}).graph.facts("node")
    assert facts == Facts(fps=30.0, frame_range=(2, 3), size=(8, 6), offset=0)
    (tmp_path / "old.py").write_text(
        "from vfxmodal.graph import NodeType\nclass Old(NodeType):\n    op = 'old'\n    output = 'image'\n"
        "    def facts(self, chk):\n        return {'fps': 24}\nNODE = Old\n"
    )
    monkeypatch.setenv("VFXMODAL_NODE_PATH", str(tmp_path))
    monkeypatch.setattr(graph, "_LOADED", {})
    assert NodeHarness("old").problems() == ["node: facts returned dict, not vfxmodal.values.Facts"]


def test_a_plugin_with_an_unknown_kind_or_a_bug_is_told_apart(tmp_path, monkeypatch):
    (tmp_path / "odd.py").write_text(
        "from vfxmodal.graph import NodeType\nclass Odd(NodeType):\n    op = 'odd'\n    output = 'mesh'\nNODE = Odd\n"
    )
    (tmp_path / "boom.py").write_text(
        "from vfxmodal.graph import NodeType\nclass Boom(NodeType):\n    op = 'boom'\n    output = 'image'\n"
        "    def compute(self, ctx):\n        return 1 / 0\nNODE = Boom\n"
    )
    monkeypatch.setenv("VFXMODAL_NODE_PATH", str(tmp_path))
    monkeypatch.setattr(graph, "_LOADED", {})
    with pytest.raises(GraphError, match="output has kind 'mesh', which is not registered"):
        load_op("odd")
    with pytest.raises(NodeError, match=r"node \(boom\): internal error: ZeroDivisionError") as err:
        NodeHarness("boom").evaluate()
    assert err.value.internal and isinstance(err.value.__cause__, ZeroDivisionError)


def test_required_parameters_are_declared(staged):
    for op in available_ops():
        node = load_op(op)
        required = {k for k, p in node.params.items() if p.default is REQUIRED}
        assert required == set(REQUIRED_PARAMS.get(op, {})), op


def test_in_a_shot_an_edit_moves_the_hashes_downstream_of_it_only(staged):
    from vfxmodal.graph.shot import load_shot

    (staged / "s.yaml").write_text(
        "vfxmodal: 1\nshot: s\nframes: 1001-1010\nfps: 24\nnodes:\n"
        "  plate: {op: read, params: {path: plate.####.png, fps: 60}}\n"
        "  modes: {op: modes, params: {path: modes.exr}}\n"
        "  poke: {op: force_track, params: {kind: impulse, point: [10, 10], strength: 5, at: 1002}}\n"
        "  sim: {op: simulate, inputs: {modes: modes, forces: [poke]}}\n"
        "  warp: {op: warp, inputs: {image: plate, modes: modes, state: sim}}\n"
        "  out: {op: write, inputs: {image: warp}, params: {path: out/t.####.exr}}\n"
    )

    def hashes(*sets):
        g = load_shot(staged / "s.yaml", sets=list(sets), cache_dir=staged / "c")
        return {n: g.hash(n, 1003) for n in g.nodes}

    base = hashes()
    moved = {n for n, h in hashes("poke.strength=6").items() if h != base[n]}
    assert moved == {"poke", "sim", "warp", "out"}
    moved = {n for n, h in hashes("out.pixel=float").items() if h != base[n]}
    assert moved == {"out"}
    moved = {n for n, h in hashes("warp.gain=2").items() if h != base[n]}
    assert moved == {"warp", "out"}


def test_a_plate_through_a_symlink_hashes_as_the_plate_itself(tmp_path):
    """The same files reached by another path (a symlinked footage folder, as in the README's walk)
    are the same analysis: read paths are hashed by their real path; the writer's own path is not."""
    from staging import GOOD, stage_files

    from vfxmodal.graph.shot import load_shot

    real = stage_files(tmp_path / "real")
    (tmp_path / "link").symlink_to(real)
    (real / "t.yaml").write_text(GOOD)
    a, b = load_shot(real / "t.yaml"), load_shot(tmp_path / "link" / "t.yaml")
    assert a.hash("sim", 1001) == b.hash("sim", 1001)
    (real / "u.yaml").write_text(GOOD.replace("path: plate.####.png", "path: plate/plate.####.png"))
    assert load_shot(real / "u.yaml").hash("plate", 1001) != a.hash("plate", 1001)  # another file, same pixels
