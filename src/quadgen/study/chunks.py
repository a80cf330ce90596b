"""A study's chunks on disk (DIR/chunks/): one .npz per chunk of flights, written atomically
(a temporary file in the same folder, then renamed), each holding its study file's fingerprint,
so that a run that stops keeps every chunk it finished and `--resume` flies only the others.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from quadgen.study.replaced import replaced
from quadgen.study.spec import Study, StudyError

FOLDER = "chunks"
NAME = re.compile(r"(\d{12})-(\d{12})\.npz")


def grid(study: Study) -> list[tuple[int, int]]:
    """The chunks [first, stop) of the study's flights."""
    return [(first, min(first + study.chunk, study.flights)) for first in range(0, study.flights, study.chunk)]


def path_of(out: Path, first: int, stop: int) -> Path:
    return out / FOLDER / f"{first:012d}-{stop:012d}.npz"


def write(out: Path, study: Study, first: int, stop: int, columns: dict) -> None:
    folder = out / FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    arrays = {f"column.{name}": value for name, value in columns.items() if name != "paths"}
    for name, value in columns.get("paths", {}).items():
        arrays[f"paths.{name}"] = value
    replaced(path_of(out, first, stop), lambda file: np.savez(file, fingerprint=np.array(study.fingerprint), **arrays),
             durable=True)


def read(path: Path) -> tuple[str, dict]:
    """(fingerprint, columns) of a chunk file, its paths (if any) under "paths"."""
    with np.load(path, allow_pickle=False) as data:
        columns = {name.removeprefix("column."): data[name] for name in data.files if name.startswith("column.")}
        paths = {name.removeprefix("paths."): data[name] for name in data.files if name.startswith("paths.")}
        fingerprint = str(data["fingerprint"])
    if paths:
        columns["paths"] = paths
    return fingerprint, columns


def finished(out: Path, study: Study) -> dict[tuple[int, int], Path]:
    """The chunks of this study already on disk; a chunk of another study (its file since
    changed), or off this study's grid, is a StudyError: resuming would mix two studies."""
    folder = out / FOLDER
    if not folder.is_dir():
        return {}
    on_grid = set(grid(study))
    found = {}
    for path in sorted(folder.iterdir()):
        match = NAME.fullmatch(path.name)
        if match is None:
            continue
        bounds = (int(match[1]), int(match[2]))
        try:
            fingerprint, _ = read(path)
        except (OSError, ValueError, KeyError) as error:
            raise StudyError(f"{path}: not a readable chunk ({error}); remove it to fly its flights again") from None
        if fingerprint != study.fingerprint or bounds not in on_grid:
            raise StudyError(f"{out}: holds chunks of another study (or of this file before it changed); "
                             f"choose another --out, or remove {folder}")
        found[bounds] = path
    return found
