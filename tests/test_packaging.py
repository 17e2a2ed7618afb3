"""What pip installs: every package of the source tree, so a fresh (non-editable) install imports."""

from __future__ import annotations

import ast
import re

from conftest import ROOT


def test_every_package_in_the_tree_is_installed():
    line = re.search(r"^packages\s*=\s*(\[.*\])$", (ROOT / "pyproject.toml").read_text(), re.MULTILINE).group(1)
    listed = set(ast.literal_eval(line))
    found = {".".join(p.parent.relative_to(ROOT).parts) for top in ("pmke", "viz")
             for p in (ROOT / top).rglob("__init__.py")}
    assert found == listed, f"pyproject's packages miss {sorted(found - listed)} or list {sorted(listed - found)}"
