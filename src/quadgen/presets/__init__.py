"""The shipped parameter presets, one TOML file each (sources cited in the file), read as they are.

Both the runtime (`quadgen.params.Params.preset`, which validates a table) and code generation
(the explorer page's preset menu) read presets here: this module needs neither NumPy nor SymPy,
so that codegen need not import the runtime's API to know them.
"""

from __future__ import annotations

import tomllib
from importlib import resources


def names() -> tuple[str, ...]:
    """The presets' names, sorted: their files' names without `.toml`."""
    files = resources.files(__name__).iterdir()
    return tuple(sorted(p.name.removesuffix(".toml") for p in files if p.name.endswith(".toml")))


def table(name: str) -> dict:
    """The preset `name` (one of `names()`) as its file's raw TOML table, unvalidated."""
    return tomllib.loads((resources.files(__name__) / f"{name}.toml").read_text(encoding="utf-8"))
