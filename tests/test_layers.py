"""The layers run one way: datasets at the bottom, the parts on it, cli and demo on top (pyproject's contract)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = Path(sys.executable).with_name("lint-imports")


def _lint(root: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(root)}
    return subprocess.run([str(LINT), "--no-cache"], cwd=root, env=env, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def lint_available():
    if not LINT.is_file():
        pytest.skip("import-linter is not installed (it comes with the test extra)")


def test_the_import_contract_holds(lint_available):
    r = _lint(ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "2 kept, 0 broken" in r.stdout


@pytest.mark.parametrize("module,wrong", [
    ("datasets/geometry.py", "from ..robot_check import kinematics"),
    ("generators/scenes/grasps.py", "from ..pix2pix import networks"),
    ("robot_check/ik.py", "from ..generators.scenes import render"),
])
def test_a_wrong_way_import_breaks_it(lint_available, tmp_path, module, wrong):
    shutil.copytree(ROOT / "pix2grasp", tmp_path / "pix2grasp", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    path = tmp_path / "pix2grasp" / module
    path.write_text(path.read_text() + f"\n{wrong}  # noqa: E402\n")
    r = _lint(tmp_path)
    assert r.returncode != 0 and "BROKEN" in r.stdout, r.stdout + r.stderr
