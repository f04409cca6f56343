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
from typing import Any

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


MAX_FILE_MB_DEFAULT = 100.0
"""The default cap on any one input file (scene, URDF, SRDF, mesh), in MB."""


class InputTooLarge(ValueError):
    """An input file over the size cap (:func:`max_file_bytes`); the message names the file, the
    cap and how to raise it.
    """


def max_file_bytes() -> int:
    """The cap on one input file: ``OIRRT3D_MAX_FILE_MB`` (what ``oirrt3d --max-file-mb`` sets),
    else :data:`MAX_FILE_MB_DEFAULT`. Reading a huge file is refused at once rather than taking
    minutes and gigabytes (a 5.2 M-triangle STL took 68 s and 7.1 GB).
    """
    text = os.environ.get("OIRRT3D_MAX_FILE_MB")
    try:
        mb = float(text) if text else MAX_FILE_MB_DEFAULT
    except ValueError:
        raise ValueError(f"OIRRT3D_MAX_FILE_MB: expected a number of MB, got {text!r}") from None
    if not mb > 0:
        raise ValueError(f"OIRRT3D_MAX_FILE_MB: expected a positive number of MB, got {text!r}")
    return int(mb * 1e6)


def check_size(path: str | Path) -> None:
    """Raise :class:`InputTooLarge` when ``path`` is over :func:`max_file_bytes`."""
    size, cap = Path(path).stat().st_size, max_file_bytes()
    if size > cap:
        raise InputTooLarge(
            f"{path}: {size / 1e6:.1f} MB is over the {cap / 1e6:g} MB limit on an input file; raise it with"
            " oirrt3d --max-file-mb N (or OIRRT3D_MAX_FILE_MB=N)"
        )


def read_bytes_limited(path: str | Path) -> bytes:
    """A file's bytes, after :func:`check_size`."""
    check_size(path)
    return Path(path).read_bytes()


def read_text_limited(path: str | Path) -> str:
    """A UTF-8 file's text, after :func:`check_size`."""
    return read_bytes_limited(path).decode("utf-8")


def current_umask() -> int:
    """The process's umask, read without setting it (``os.umask`` can only set it, which would
    race with other threads); 0o022 where the system does not tell (no ``/proc``).
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    return 0o022


def destination(path: str | Path) -> Path:
    """Where writing ``path`` puts the data: the file itself, or the file a symbolic link at
    ``path`` points to (written through; the link stays a link).
    """
    path = Path(path)
    return Path(os.path.realpath(path)) if path.is_symlink() else path


def check_writable(path: str | Path) -> None:
    """Raise the ``OSError`` that :func:`write_atomic` would meet in ``path``'s folder (for
    instance ``PermissionError``), naming ``path``: so that a command finds out before it works,
    not after.
    """
    fd, tmp = _temporary(destination(path), path)
    os.close(fd)
    os.unlink(tmp)


def _temporary(target: Path, path: str | Path) -> tuple[int, str]:
    """A new temporary file beside ``target``; an error names ``path``, what the user gave."""
    try:
        return tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:
        raise type(exc)(exc.errno, f"cannot write there ({exc.strerror})", str(path)) from None


def write_atomic(path: str | Path, text: str | bytes) -> None:
    """Write a file (text as UTF-8, or bytes) whole or not at all: a crash never leaves half a
    file in its place, and once this returns the data is on the disk.

    A new file gets the usual mode under the process's umask (0644 under 022), an existing one
    keeps its mode; a symbolic link at ``path`` is written through to its target. An error names
    ``path``, not the temporary file.

    Safe from any thread: it touches only its own temporary file, and no process-wide state
    such as the umask.
    """
    target = destination(path)
    fd, tmp = _temporary(target, path)
    try:
        # mkstemp makes 0600; give the mode the file already has, else the umask's
        mode = target.stat().st_mode & 0o777 if target.exists() else 0o666 & ~current_umask()
        os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as f:
            f.write(text if isinstance(text, bytes) else text.encode("utf-8"))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
        _sync_folder(target.parent)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise type(exc)(exc.errno, exc.strerror, str(path)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_figure(figure, path: str | Path, **savefig: Any) -> None:
    """Save a matplotlib figure as PNG through :func:`write_atomic` (``savefig``: its keywords)."""
    import io

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", **savefig)
    write_atomic(path, buffer.getvalue())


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
