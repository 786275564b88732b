"""Every package exposes its public API lazily and completely, and importing one costs nothing."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

LAZY_PACKAGES = ["codec", "agents", "transport", "swarm", "trials", "ground", "sim", "pipeline"]


@pytest.mark.parametrize("package", LAZY_PACKAGES)
def test_every_public_name_resolves(package) -> None:
    module = importlib.import_module(package)
    for name in module.__all__:
        assert getattr(module, name) is not None, f"{package}.{name}"


@pytest.mark.parametrize("package", LAZY_PACKAGES)
def test_an_unknown_name_is_an_attribute_error_naming_it(package) -> None:
    module = importlib.import_module(package)
    with pytest.raises(AttributeError, match="no_such_thing"):
        module.no_such_thing  # noqa: B018


def test_importing_the_packages_loads_neither_zenoh_nor_opencv() -> None:
    code = (
        f"import sys, {', '.join(LAZY_PACKAGES)}, emberline.cli; "
        "print('zenoh' in sys.modules, 'cv2' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
