"""What pip installs: every package of the source tree, so a fresh (non-editable) install imports."""

from __future__ import annotations

import pytest

from helpers import ROOT


def test_every_package_in_the_tree_is_installed():
    tomllib = pytest.importorskip("tomllib")  # Python 3.11
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(setuptools["packages"])
    assert setuptools["package-dir"] == {"pmke_viz": "viz"}  # the top-level viz/ folder installs as pmke_viz
    found = set()
    for init in [*(ROOT / "pmke").rglob("__init__.py"), *(ROOT / "viz").rglob("__init__.py")]:
        parts = init.parent.relative_to(ROOT).parts
        found.add(".".join(("pmke_viz", *parts[1:]) if parts[0] == "viz" else parts))
    assert found == listed, f"pyproject's packages miss {sorted(found - listed)} or list {sorted(listed - found)}"
