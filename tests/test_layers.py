"""The import-layering check (scripts/check_layers.py): the tree follows the rules, and a copy
with a planted violation of each kind fails."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "scripts" / "check_layers.py"
_spec = importlib.util.spec_from_file_location("check_layers", SCRIPT)
layers = sys.modules["check_layers"] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(layers)


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    """A copy of our packages' Python sources, to plant violations in."""

    def not_source(folder: str, names: list[str]) -> list[str]:
        return [n for n in names if not n.endswith(".py") and not (Path(folder) / n).is_dir() or n == "__pycache__"]

    for package in layers.PACKAGES:
        shutil.copytree(ROOT / package, tmp_path / package, ignore=not_source)
    return tmp_path


def _append(path: Path, text: str) -> None:
    path.write_text(path.read_text() + "\n" + text + "\n")


def test_the_tree_follows_the_rules():
    proc = subprocess.run([sys.executable, str(SCRIPT)], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "every one within the rules" in proc.stdout


def test_the_copy_passes(tree):
    assert layers.check(tree)[0] == []


@pytest.mark.parametrize(
    "file, planted, imported",
    [
        ("statespaces/geometry.py", "from ompl_mamp.errors import UserError", "ompl_mamp.errors"),
        ("primitives/lattice.py", "import ompl_mamp.solution", "ompl_mamp.solution"),
        ("mamp_base/files.py", "from statespaces import tractor_trailer", "statespaces.tractor_trailer"),
        ("ompl_mamp/validate.py", "from ompl_mamp.single import make_planner", "ompl_mamp.single"),
        ("ompl_mamp/single/base.py", "from ..multi import solve_multi", "ompl_mamp.multi"),
        ("ompl_mamp/improve/ocp.py", "from primitives.store import load_default", "primitives.store"),
        ("ompl_mamp/commands/plot.py", "def f():\n    from ompl_mamp.multi.cbs import cbs", "ompl_mamp.multi.cbs"),
        ("ompl_mamp/api.py", "from ompl_mamp import commands", "ompl_mamp.commands"),
    ],
)
def test_a_planted_violation_fails(tree, file, planted, imported):
    _append(tree / file, planted)
    violations = layers.check(tree)[0]
    assert [(str(v.file), v.imported) for v in violations] == [(file, imported)], violations


def test_the_command_fails_on_a_violation(tree):
    _append(tree / "primitives" / "store.py", "from ompl_mamp.files import output")
    proc = subprocess.run([sys.executable, str(SCRIPT), str(tree)], capture_output=True, text=True)
    assert proc.returncode == 1, proc.stdout
    assert proc.stdout.startswith("primitives/store.py:") and "imports ompl_mamp.files (layer primitives" in proc.stdout


def test_a_module_in_no_layer_fails(tree):
    (tree / "ompl_mamp" / "newthing.py").write_text("x = 1\n")
    violations = layers.check(tree)[0]
    assert [(str(v.file), v.why) for v in violations] == [
        ("ompl_mamp/newthing.py", "the module is in no layer: add it to LAYERS")
    ]


def test_an_exception_that_no_longer_occurs_fails(tree):
    discs = tree / "ompl_mamp" / "collision" / "discs.py"
    discs.write_text(discs.read_text().replace("from ompl_mamp.single.base import LatticeState, Move\n", ""))
    violations = layers.check(tree)[0]
    assert [(v.importer, v.imported) for v in violations] == [("ompl_mamp.collision.discs", "ompl_mamp.single.base")]
    assert "no longer occurs" in violations[0].why


def test_layer_of_takes_the_longest_prefix():
    assert layers.layer_of("ompl_mamp.multi.cbs") == "multi"
    assert layers.layer_of("ompl_mamp.scenario") == "neutral"
    assert layers.layer_of("ompl_mamp.__init__") == "package"
    assert layers.layer_of("ompl_mamp.multiverse") is None  # a prefix is a whole dotted name
