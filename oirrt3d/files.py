"""Files: writing them so that nothing already there is lost or half-written, and knowing
which files a scene was read from (to tell later whether it changed).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path

_READ: ContextVar[list[Path] | None] = ContextVar("oirrt3d_files_read", default=None)


def note_read(path: str | Path) -> None:
    """Record that ``path`` was read, for the innermost :func:`reading` block (if any)."""
    files = _READ.get()
    if files is not None:
        files.append(Path(path).resolve())


@contextmanager
def reading() -> Iterator[list[Path]]:
    """Collect the files :func:`note_read` records inside the block (each thread its own)."""
    files: list[Path] = []
    token = _READ.set(files)
    try:
        yield files
    finally:
        _READ.reset(token)


def hash_files(paths: Iterable[str | Path]) -> str:
    """``"sha256:<hex>"`` over the files' names and contents, in order, each file once (a missing
    file counts as missing, so the hash changes).
    """
    digest = hashlib.sha256()
    seen: set[Path] = set()
    for p in map(Path, paths):
        if p in seen:
            continue
        seen.add(p)
        digest.update(p.name.encode("utf-8") + b"\0")
        try:
            digest.update(hashlib.sha256(p.read_bytes()).digest())
        except OSError:
            digest.update(b"missing")
    return "sha256:" + digest.hexdigest()


def write_atomic(path: str | Path, text: str | bytes) -> None:
    """Write a file (text as UTF-8, or bytes) whole or not at all: a crash never leaves half a
    file in its place, and once this returns the data is on the disk.

    Safe from any thread: it touches only its own temporary file, and no process-wide state
    such as the umask.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        # mkstemp makes 0600; give the mode the file already has, else the usual 0644
        mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
        os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as f:
            f.write(text if isinstance(text, bytes) else text.encode("utf-8"))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        _sync_folder(path.parent)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _sync_folder(folder: Path) -> None:
    """Make the rename durable too (where the platform lets a folder be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
