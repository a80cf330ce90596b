"""The NumPy target: a pure-Python vectorized module, for machines without a compiler."""

from __future__ import annotations

from quadgen.codegen.printing import header_lines, template_context
from quadgen.codegen.python_printers import numpy_printer
from quadgen.codegen.straight_line import StraightLine
from quadgen.model import Model
from quadgen.render import render


def files(model: Model, code: dict[str, StraightLine]) -> dict[str, str]:
    shared = template_context(model, numpy_printer(), code)
    return {
        f"numpy/{name}": render(f"numpy/{template}", header=header_lines(model, f"templates/numpy/{template}"), **shared)
        for name, template in (("__init__.py", "__init__.py.jinja"), (f"{model.name}.py", "model.py.jinja"))
    }
