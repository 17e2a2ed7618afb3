"""Writing outputs whole or not at all: build them in a temporary folder, then move them in."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def staged(dest: Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``dest``; on success move its files into ``dest``.

    Files are moved one by one with ``os.replace`` (atomic per file) after everything
    has been produced, so a failure leaves ``dest`` untouched; other files already in
    ``dest`` are kept (``--out .`` must not wipe a folder).
    """
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))
    try:
        yield tmp
        if not dest.exists():
            tmp.chmod(0o755)  # mkdtemp makes it private; outputs are meant to be shared
            tmp.rename(dest)
            return
        for src in sorted(p for p in tmp.rglob("*") if p.is_file()):
            target = dest / src.relative_to(tmp)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary sibling file and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o644)  # mkstemp makes it private
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
