"""Write outputs into a temporary folder and rename them into place.

A failed run leaves nothing half-written: the temporary folder is removed and
any previous output at the destination is left as it was.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ._errors import EigenbodyError

__all__ = ["atomic_output_dir", "atomic_write_text", "read_json"]


@contextlib.contextmanager
def atomic_output_dir(dest: str | os.PathLike, overwrite: bool = False) -> Iterator[Path]:
    """Yield a fresh temporary folder beside ``dest``; rename it to ``dest`` on success.

    Parameters
    ----------
    dest : path
        The folder to create.
    overwrite : bool
        Replace an existing ``dest`` (only after the new one is complete).
        Without it an existing, non-empty ``dest`` is an error.
    """
    dest = Path(dest).absolute()
    if dest.exists() and not dest.is_dir():
        raise EigenbodyError(f"{dest}: output path exists and is not a folder")
    if dest.exists() and any(dest.iterdir()) and not overwrite:
        raise EigenbodyError(
            f"{dest}: output folder exists and is not empty; pass --overwrite to replace it"
        )
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.tmp-", dir=dest.parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if dest.exists():
        old = dest.parent / f".{dest.name}.old-{os.getpid()}"
        shutil.rmtree(old, ignore_errors=True)
        os.replace(dest, old)
    os.replace(tmp, dest)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write a text file through a temporary file and an atomic rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def read_json(path: str | os.PathLike, what: str = "JSON file"):
    """Read a JSON file, raising :class:`EigenbodyError` naming the file on any problem."""
    path = Path(path)
    if not path.is_file():
        raise EigenbodyError(f"{path}: {what} not found")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise EigenbodyError(f"{path}: cannot read {what}: {exc}") from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise EigenbodyError(
            f"{path}: {what} is not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg});"
            " the file may be truncated"
        ) from exc
