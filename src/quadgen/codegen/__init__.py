"""Code generators, one module per target, each `files(model, code) -> {relative path: text}`.

`code` holds every function of the model after its one CSE pass (`straight_lines`), shared by all
targets. A target owns the folder of `generated/` named after it; `quadgen generate` replaces
exactly the folders of the targets it renders.
"""

from __future__ import annotations

from importlib import import_module

# Importing this package needs no SymPy (the CLI lists the targets in its help).
TARGETS = ("c", "extension", "numpy", "casadi", "javascript", "explorer")


def straight_lines(model) -> dict:
    """Every function of the model as straight-line code (`common.StraightLine`): one CSE pass each."""
    from quadgen.codegen.common import straight_line

    return {fn.name: straight_line(model, fn) for fn in model.functions}


def files(target: str, model, code: dict | None = None) -> dict[str, str]:
    return import_module(f"quadgen.codegen.{target}").files(model, code or straight_lines(model))
