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

from pmke.exceptions import ResultError

_MARK = ".pmke-staging"  # inside every staging folder: the pid of the process writing it
LAST = ("compare.md", "compare.json", "index.html")  # moved last: they link to everything else


def check_destination(dest: str | Path) -> Path:
    """Refuse, before any work, a destination folder that could not be written: a file in its place
    or on its way, or a place without write permission (ResultError, one line)."""
    dest = Path(dest)
    if dest.exists() and not dest.is_dir():
        raise ResultError(f"{dest}: exists and is not a folder")
    parent = dest.resolve().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ResultError(f"{dest}: {parent} is a file, not a folder")
    if not os.access(dest if dest.exists() else parent, os.W_OK | os.X_OK):
        raise ResultError(f"{dest}: no permission to write in {dest if dest.exists() else parent}")
    return dest


def sweep_stale(parent: Path) -> list[Path]:
    """Remove the staging folders in ``parent`` left by pmke processes that no longer run (a SIGKILL)."""
    gone = []
    for folder in parent.glob(".*.*"):
        mark = folder / _MARK
        try:
            pid = int(mark.read_text())
        except (OSError, ValueError):
            continue  # not a pmke staging folder, or one being created
        if not _alive(pid):
            shutil.rmtree(folder, ignore_errors=True)
            gone.append(folder)
    return gone


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextmanager
def staged(dest: str | Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``dest``; on success move its files into ``dest``.

    Into an existing folder the files go one by one, the index files (:data:`LAST`) last, so
    an interrupted merge never leaves an index linking to results not yet there. Stale
    staging folders of dead processes beside ``dest`` are swept first.
    """
    dest = check_destination(dest)
    try:
        dest.parent.mkdir(parents=True, exist_ok=True)
        sweep_stale(dest.resolve().parent)
        tmp = Path(tempfile.mkdtemp(prefix=f".{dest.resolve().name or 'out'}.", dir=dest.resolve().parent))
        (tmp / _MARK).write_text(str(os.getpid()))
    except OSError as exc:
        raise ResultError(f"{dest}: cannot write here: {exc.strerror or exc}") from None
    try:
        yield tmp
        (tmp / _MARK).unlink()
        if not dest.exists():
            tmp.chmod(0o755)  # mkdtemp makes it private; outputs are meant to be shared
            tmp.rename(dest)
            return
        files = sorted((p for p in tmp.rglob("*") if p.is_file()), key=lambda p: (p.name in LAST, str(p)))
        for src in files:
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
