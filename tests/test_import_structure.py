"""The package's imports run one way (scripts/check_imports.py), and the checker finds what it
should on a small made-up package."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "check_imports.py"


@pytest.fixture(scope="module")
def checker():
    spec = importlib.util.spec_from_file_location("check_imports", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["check_imports"] = module
    spec.loader.exec_module(module)
    return module


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "geodesic_transfer"
    for name, text in {"__init__.py": "", **files}.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


def test_the_package_imports_run_one_way():
    result = subprocess.run([sys.executable, str(SCRIPT)], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr


def test_every_layer_unit_is_a_module_of_the_package(checker):
    package = ROOT / "geodesic_transfer"
    for layer in checker.LAYERS:
        for unit in layer:
            if unit == checker.PACKAGE:
                continue
            assert (package / unit).is_dir() or (package / f"{unit}.py").is_file(), unit


def test_a_clean_package_passes(checker, tmp_path):
    root = _package(
        tmp_path,
        {
            "errors.py": "class E(Exception): ...\n",
            "robot/__init__.py": "from geodesic_transfer.errors import E\n",
            "metrics/__init__.py": "from geodesic_transfer.robot import E\nfrom . import base\n",
            "metrics/base.py": "def f():\n    import matplotlib\n",
        },
    )
    assert checker.check(root) == []


def test_a_cycle_an_upward_import_and_a_local_import_are_found(checker, tmp_path):
    root = _package(
        tmp_path,
        {
            "robot/__init__.py": "from geodesic_transfer.motion import x\n",
            "motion/__init__.py": "x = 1\nfrom geodesic_transfer.robot import y\n",
            "human/__init__.py": "def f():\n    from geodesic_transfer.robot import y\n",
            "errors.py": "from geodesic_transfer.pipeline import z\n",
        },
    )
    offences = "\n".join(checker.check(root))
    assert "cycle between units: motion <-> robot" in offences
    assert "geodesic_transfer/errors.py:1: errors (layer 0) imports geodesic_transfer.pipeline" in offences
    assert "geodesic_transfer/human/__init__.py:2: function-local import of geodesic_transfer.robot" in offences


def test_the_command_line_may_import_lazily(checker, tmp_path):
    root = _package(tmp_path, {"cli.py": "def main():\n    from geodesic_transfer.robot import x\n"})
    assert checker.check(root) == []


def test_a_cycle_between_modules_of_one_unit_is_found(checker, tmp_path):
    root = _package(
        tmp_path,
        {
            "collision/__init__.py": "",
            "collision/a.py": "from geodesic_transfer.collision.b import f\n",
            "collision/b.py": "from geodesic_transfer.collision.a import g\n",
        },
    )
    assert any("cycle between modules" in o for o in checker.check(root))


def test_no_unit_imports_the_offline_asset_builder(checker, tmp_path):
    root = _package(tmp_path, {"pipeline/__init__.py": "from geodesic_transfer.collision_fitting import x\n"})
    assert any("offline tool" in o for o in checker.check(root))
