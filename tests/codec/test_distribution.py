"""The codec as a distribution of its own: its wheel, installed into a fresh virtual environment
that has no numpy, OpenCV, Zenoh or matplotlib at all (a real install, not blocked imports),
pulls in construct and nothing else of ours, and passes the codec's own tests there.

Needs the package index for construct and pytest (the suite's own install needs it too);
without it the test skips and says so.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

# a wheel build and an install: nothing here waits on real time
pytestmark = [pytest.mark.slow, pytest.mark.timeout(300), pytest.mark.xdist_group("wheel")]

ROOT = Path(__file__).resolve().parents[2]
#: the codec's tests that need nothing but the codec and pytest
SUBSET = [
    "test_auth.py",
    "test_bits.py",
    "test_encode_errors.py",
    "test_golden.py",
    "test_inspector.py",
    "test_keys.py",
    "test_versioning.py",
]
OURS_NOT_WANTED = ("numpy", "opencv-python-headless", "eclipse-zenoh", "matplotlib", "emberline")


def _run(cmd, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=240, **kw)


def test_the_wheel_installs_alone_and_passes_the_codec_tests(tmp_path):
    wheels = tmp_path / "wheels"
    pip = [sys.executable, "-m", "pip"]
    # built from a copy: an in-tree build would leave build/ inside the package directory
    source = tmp_path / "src"
    skip = shutil.ignore_patterns("__pycache__", "build", "*.egg-info")
    shutil.copytree(ROOT / "codec", source, ignore=skip)
    done = _run([*pip, "wheel", str(source), "--no-deps", "--no-build-isolation",
                 "-q", "-w", str(wheels)])  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    (wheel,) = wheels.glob("emberline_codec-*.whl")
    with zipfile.ZipFile(wheel) as z:
        meta = z.read(next(n for n in z.namelist() if n.endswith("/METADATA"))).decode()
        names = z.namelist()
    requires = [line.split(":", 1)[1].strip() for line in meta.splitlines()
                if line.startswith("Requires-Dist:")]  # fmt: skip
    assert [r.split(">")[0].split("=")[0].strip() for r in requires] == ["construct"]
    assert "codec/SPEC.md" in names and "codec/py.typed" in names
    pins = [f"construct=={metadata.version('construct')}", f"pytest=={metadata.version('pytest')}"]
    got = _run([*pip, "download", "-q", "-d", str(wheels), *pins])
    if got.returncode != 0:
        pytest.skip(f"the package index is not reachable here: {got.stderr.strip()[-200:]}")
    venv = tmp_path / "venv"
    assert _run([sys.executable, "-m", "venv", "--without-pip", str(venv)]).returncode == 0
    python = venv / "bin" / "python"
    done = _run([*pip, "--python", str(python), "install", "-q", "--no-index", "--find-links",
                 str(wheels), wheel.name.split("-")[0].replace("_", "-"), "pytest"])  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    listed = _run([*pip, "--python", str(python), "list", "--format", "json"])
    installed = {p["name"].lower() for p in json.loads(listed.stdout)}
    assert {"emberline-codec", "construct"} <= installed
    assert not installed & set(OURS_NOT_WANTED), installed
    # the tests run from a directory of their own: `import codec` is the installed one
    work = tmp_path / "t"
    work.mkdir()
    for name in SUBSET:
        shutil.copy(ROOT / "tests" / "codec" / name, work / name)
    (work / "pytest.ini").write_text("[pytest]\naddopts = -p no:cacheprovider\n")
    where = _run([str(python), "-c", "import codec, sys; print(codec.__file__); "
                  "import importlib.util as u; print(u.find_spec('numpy'))"], cwd=work)  # fmt: skip
    assert where.stdout.split()[0].startswith(str(venv)) and where.stdout.split()[1] == "None"
    tests = _run([str(python), "-m", "pytest", "-q", str(work)], cwd=work)
    assert tests.returncode == 0, tests.stdout[-3000:]
    assert " passed" in tests.stdout
