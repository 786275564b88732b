"""codec is standalone: it imports and round-trips with numpy, cv2 and zenoh unimportable."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import codec

ROOT = Path(codec.__file__).resolve().parent.parent

SCRIPT = r"""
import importlib.abc
import sys

BLOCKED = {"numpy", "cv2", "zenoh"}


class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"{name} is blocked in this test")
        return None


sys.meta_path.insert(0, Blocker())
for name in list(sys.modules):
    if name.split(".")[0] in BLOCKED:
        del sys.modules[name]

try:
    import numpy  # noqa: F401
except ImportError:
    pass
else:
    raise SystemExit("the blocker does not work")

import codec

msg = codec.Guidance(
    sender=1, seq=2, ts_ms=3, term=4, gsd_m=0.2, eps_m=0.6,
    pose=codec.Pose(10.0, 20.0, 80.0, 1.0), v_mps=12.0,
    polylines=(codec.Polyline(((10.0, 30.0), (25.0, 41.0), (40.0, 35.5)), True),),
)
back = codec.decode(codec.encode(msg, key=b"k"), key=b"k")
assert back.polylines[0].closed and len(back.polylines[0].points) == 3
assert not BLOCKED & {m.split(".")[0] for m in sys.modules}
print("standalone ok", codec.__file__)
"""


@pytest.mark.slow
def test_codec_imports_and_round_trips_without_numpy_cv2_or_zenoh() -> None:
    result = subprocess.run(
        [sys.executable, "-I", "-c", f"import sys; sys.path.insert(0, {str(ROOT)!r})\n{SCRIPT}"],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr
    assert "standalone ok" in result.stdout
    assert str(ROOT / "codec") in result.stdout
