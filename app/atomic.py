"""Files and folders written whole or not at all: under a temporary name, renamed when complete.

A trace, an export or a report that fails half-way (bad input found mid-run, a full disk,
Ctrl-C) leaves the file that was there before untouched and no partial file behind:
`os.replace` within one folder is atomic on POSIX, so a reader sees the old file or the new
one, never a mix.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO


def existing_ancestor(path: Path) -> Path:
    """The nearest folder above `path` (or `path` itself) that exists; OSError if a file is in the way."""
    probe = path.absolute()
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise NotADirectoryError(20, "is a file, not a folder", str(probe))
    return probe


@contextmanager
def whole_file(path: Path, mode: str = "w", newline: str | None = None) -> Iterator[IO]:
    """Open a temporary file beside `path`; on success it is synced and renamed to `path`,
    on any error it is removed and `path` is left as it was."""
    handle = tempfile.NamedTemporaryFile(mode, dir=path.parent, prefix=f".{path.name}.", suffix=".tmp",
                                         delete=False, encoding=None if "b" in mode else "utf-8",
                                         newline=newline)
    temp = Path(handle.name)
    try:
        yield handle
        handle.flush()
        os.fsync(handle.fileno())
        handle.close()
        os.chmod(temp, 0o644)
        os.replace(temp, path)
    except BaseException:
        handle.close()
        temp.unlink(missing_ok=True)
        raise


def write_whole(path: Path, text: str) -> None:
    """Write a text file whole (see `whole_file`)."""
    with whole_file(path) as handle:
        handle.write(text)


@contextmanager
def whole_folder(out: Path) -> Iterator[Path]:
    """A staging folder whose files are moved into `out` only when the block completes.

    `out` need not exist (its missing parents are made at the end); files already in `out`
    that the block does not write are kept, those it writes are replaced one by one.  On any
    error the staging folder is removed and nothing of `out` has changed."""
    base = existing_ancestor(out.parent)
    staging = Path(tempfile.mkdtemp(dir=base, prefix=f".{out.name}.", suffix=".tmp"))
    try:
        yield staging
        if not out.exists():
            out.parent.mkdir(parents=True, exist_ok=True)
            os.chmod(staging, 0o755)
            os.rename(staging, out)
            return
        for item in sorted(staging.iterdir()):
            os.replace(item, out / item.name)
        staging.rmdir()
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
