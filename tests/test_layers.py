"""The package layering holds (the import-linter contracts in ``pyproject.toml``), and building
the ``emberline`` parser stays cheap: no OpenCV, no Zenoh."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_every_import_contract_is_kept():
    lint_imports = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if lint_imports is None:
        pytest.skip("lint-imports is not installed (pip install -e '.[test]')")
    done = subprocess.run(
        [lint_imports, "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-1000:]
    assert " 0 broken" in done.stdout, done.stdout[-3000:]


def test_building_the_parser_imports_neither_opencv_nor_zenoh():
    code = (
        "import sys\n"
        "from emberline.cli import build_parser\n"
        "parser = build_parser()\n"
        "assert parser.parse_args(['swarm', '--inproc']).command == 'swarm'\n"
        "heavy = ('cv2', 'zenoh', 'matplotlib', 'construct', 'sim.world')\n"
        "print(','.join(sorted(m for m in heavy if m in sys.modules)))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "", f"building the parser imported {done.stdout.strip()}"
