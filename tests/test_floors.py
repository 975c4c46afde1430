"""The package's floors (docs/architecture.md): a module imports only from its own floor and those
below it, so that the values travel on the lowest, the math never reaches for a file or the graph,
and a node's cache key can follow exactly the code it runs (tests/test_graph_contract.py)."""

import ast
from pathlib import Path

import pytest

from vfxmodal.graph.fingerprint import FLOORS, floor_of, imported_modules, runtime_imports

ROOT = Path(__file__).resolve().parent.parent
RANK = {name: i for i, (name, _) in enumerate(FLOORS)}


def _modules():
    for path in sorted((ROOT / "vfxmodal").rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        yield ".".join(parts).removesuffix(".__init__"), path
    for path in sorted((ROOT / "nodes").glob("*.py")):
        yield "vfxmodal.nodes" + ("" if path.stem == "__init__" else f".{path.stem}"), path


def _upward(module: str, path: Path) -> list[str]:
    mine = floor_of(module)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = []
    for node in runtime_imports(ast.parse(path.read_text(), str(path))):
        names = imported_modules(node, package)
        # `from vfxmodal.io import plate` reads vfxmodal.io.plate: judge the statement by its module
        target = names[0] if isinstance(node, ast.ImportFrom) else None
        for name in [target] if target else names:
            theirs = floor_of(name)
            if theirs is not None and RANK[theirs] > RANK[mine]:
                where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path.name
                out.append(f"{where}:{node.lineno}: {module} ({mine}) imports {name} ({theirs})")
    return out


def test_every_module_is_on_a_floor():
    assert [m for m, _ in _modules() if floor_of(m) is None] == []


def test_no_module_imports_from_a_floor_above_its_own():
    found = [line for module, path in _modules() for line in _upward(module, path)]
    assert found == [], "\n".join(found)


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("from vfxmodal.io.plate import Plate\n", 1),  # math reaching for a file
        ("def f():\n    from vfxmodal.graph import kinds\n", 1),  # lazily, in a function, still counts
        ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from vfxmodal.io.plate import Plate\n", 0),
        ("from vfxmodal import __version__\n", 1),  # the facade is the top floor
        ("from vfxmodal.math.flow import upsample\n", 0),
    ],
)
def test_the_floor_check_sees_what_it_should(tmp_path, source, expected):
    path = tmp_path / "probe.py"
    path.write_text(source)
    assert len(_upward("vfxmodal.math.probe", path)) == expected
