"""The ``agents`` package exposes its public API lazily and completely."""

from __future__ import annotations

import subprocess
import sys

import agents


def test_every_public_name_resolves() -> None:
    for name in agents.__all__:
        assert getattr(agents, name) is not None, name


def test_an_unknown_name_is_an_attribute_error() -> None:
    try:
        agents.no_such_thing  # noqa: B018
    except AttributeError as exc:
        assert "no_such_thing" in str(exc)
    else:
        raise AssertionError("expected AttributeError")


def test_importing_the_package_loads_neither_zenoh_nor_opencv() -> None:
    code = "import sys, agents, emberline.cli; print('zenoh' in sys.modules, 'cv2' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
