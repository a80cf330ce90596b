"""The CasADi target: a Python module that builds casadi.Functions from the same expressions."""

from __future__ import annotations

from quadgen.codegen.printing import header_lines, template_context
from quadgen.codegen.python_printers import CasadiPrinter
from quadgen.codegen.straight_line import StraightLine
from quadgen.model import Model
from quadgen.render import render


def files(model: Model, code: dict[str, StraightLine]) -> dict[str, str]:
    shared = template_context(model, CasadiPrinter(), code)
    return {
        f"casadi/{name}": render(f"casadi/{template}", header=header_lines(model, f"templates/casadi/{template}"), **shared)
        for name, template in (("__init__.py", "__init__.py.jinja"), (f"{model.name}.py", "model.py.jinja"))
    }
