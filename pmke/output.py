"""Writing outputs whole or not at all: build them in a temporary folder, then move them in.

Files are moved into the destination one by one with ``os.replace`` (atomic per
file) only after everything has been produced, so a failure leaves the
destination untouched; other files already there are kept, so ``--out .`` never
wipes a folder. File-system trouble becomes a one-line :class:`ResultError`.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .exceptions import ResultError


@contextmanager
def staged(dest: str | Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``dest``; on success move its files into ``dest``."""
    dest = Path(dest)
    if dest.exists() and not dest.is_dir():
        raise ResultError(f"{dest}: exists and is not a folder")
    try:
        dest.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{dest.resolve().name or 'out'}.", dir=dest.resolve().parent))
    except OSError as exc:
        raise ResultError(f"{dest}: cannot write here: {exc.strerror or exc}") from None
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
    except OSError as exc:
        raise ResultError(f"{dest}: cannot write: {exc.strerror or exc}") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary sibling file and a rename."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    except OSError as exc:
        raise ResultError(f"{path}: cannot write here: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o644)  # mkstemp makes it private
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
