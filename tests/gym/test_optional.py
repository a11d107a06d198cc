"""Gymnasium stays optional: rovlab works without it, and rovlab.gym says how to get it."""

import ast
import pathlib
import subprocess
import sys

import rovlab

SRC = pathlib.Path(rovlab.__file__).parent

_BLOCK = "import sys; sys.modules['gymnasium'] = None; "


def test_rovlab_works_without_gymnasium_and_rovlab_gym_names_the_extra():
    code = (_BLOCK + "import rovlab, rovlab.sim.batch, rovlab.sim.distributions, rovlab.presets\n"
            "try:\n    import rovlab.gym\nexcept ImportError as e:\n    print('ERR', e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert 'ERR rovlab.gym needs gymnasium' in out.stdout and 'pip install "rovlab[gym]"' in out.stdout


def test_nothing_outside_rovlab_gym_imports_gymnasium():
    bad = []
    for f in sorted(SRC.rglob("*.py")):
        if f.relative_to(SRC).parts[0] == "gym":
            continue
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
            if any(n.split(".")[0] in ("gymnasium", "gym") for n in names):
                bad.append(str(f.relative_to(SRC)))
    assert not bad, bad
