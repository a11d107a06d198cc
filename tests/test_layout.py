"""The package layout of DESIGN.md: imports run one way down the data flow, ``import rovlab``
is light, and every public name resolves."""

import ast
import json
import pathlib
import subprocess
import sys

import pytest

import rovlab

SRC = pathlib.Path(rovlab.__file__).parent

#: what each part may import (besides itself), in the order of the data flow; a new arrow
#: against the flow fails here, naming the module and the import
ALLOWED = {
    "errors": set(),
    "signals": {"errors"},
    "kinematics": {"errors"},
    "_validate": {"errors"},
    "_io": {"errors"},
    "__init__": {"errors"},
    "vehicles": {"errors", "_validate", "signals"},
    "model": {"errors", "_validate", "signals", "kinematics", "vehicles"},
    "linear": {"errors", "_validate", "signals", "kinematics", "vehicles", "model"},
    "coupling": {"errors", "_validate", "signals", "linear"},
    "control": {"errors", "_validate", "signals", "kinematics", "linear"},
    "presets": {"errors", "_validate", "signals", "linear", "coupling", "control"},
    "sim": {"errors", "_validate", "_io", "signals", "kinematics", "model", "linear", "control"},
    "metrics": {"errors", "signals", "kinematics"},
    "plot": {"errors", "signals", "coupling"},
}
#: the parts at the top: studies, bench and cli may use everything below them
TOP = {"studies": {"cli", "bench"}, "bench": {"cli", "studies"}, "gym": {"cli", "bench", "studies"}, "cli": set()}


def _part(path: pathlib.Path) -> str:
    rel = path.relative_to(SRC)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _imports():
    for f in sorted(SRC.rglob("*.py")):
        tree = ast.parse(f.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for n in names:
                if n == "rovlab" or n.startswith("rovlab."):
                    yield f, n.split(".")[1] if "." in n else "__init__"


def test_imports_run_one_way_down_the_data_flow():
    bad = []
    for f, target in _imports():
        part = _part(f)
        # the package root itself (rovlab.__version__) imports nothing but errors: anyone may
        if target == part or target == "__init__":
            continue
        if part in ALLOWED:
            ok = target in ALLOWED[part]
        else:
            assert part in TOP, f"{f}: a part DESIGN.md does not list ({part})"
            ok = target not in TOP[part]
        if not ok:
            bad.append(f"{f.relative_to(SRC)} imports rovlab.{target}")
    assert not bad, "imports against the flow:\n" + "\n".join(bad)


def test_every_part_is_known():
    parts = {_part(f) for f in SRC.rglob("*.py")}
    assert parts <= set(ALLOWED) | set(TOP), parts - set(ALLOWED) - set(TOP)


def test_import_rovlab_is_light_and_leaves_matplotlib_alone():
    code = ("import sys, json, rovlab; "
            "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('matplotlib', 'control', 'slycot', 'numba', 'dask', 'xarray', 'pydantic'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == []


@pytest.mark.parametrize("name", sorted(rovlab._API))
def test_every_public_name_resolves_from_its_module(name):
    obj = getattr(rovlab, name)
    assert obj is getattr(__import__(rovlab._API[name], fromlist=[name]), name)
    assert name in dir(rovlab)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'Vehicel'"):
        rovlab.Vehicel  # noqa: B018
