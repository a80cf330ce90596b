"""A study's files, each replaced whole: written beside its place, then renamed over it, so that
a run stopped at any moment leaves each file as it was or as it is meant to be."""

from __future__ import annotations

import os
from pathlib import Path
from typing import BinaryIO, Callable

from quadgen import ctrl_c
from quadgen.files import temporary_beside


def replaced(path: Path, write: Callable[[BinaryIO], None], durable: bool = False) -> Path:
    """`write` into a file beside `path` (in the umask's mode), then rename it over `path`
    (`durable`: on disk first, as a chunk that a resumed run counts on must be). Returns `path`.

    A Ctrl-C waits for the write to end (a chunk's milliseconds, a large study's flights.parquet
    about a second): one that landed between creating the temporary file and the `finally` that
    removes it would leave the file behind."""
    with ctrl_c.held() as pressed:
        handle, temporary = temporary_beside(path)
        try:
            with os.fdopen(handle, "wb") as file:
                write(file)
                if durable:
                    file.flush()
                    os.fsync(file.fileno())
            os.replace(temporary, path)
        finally:
            Path(temporary).unlink(missing_ok=True)
    if pressed:
        raise KeyboardInterrupt
    return path
