"""The C99 target: a header and a source file that need libm alone (no allocation, no globals).

Single-point functions take fixed-size arrays; batched ones take n points stored row-major as
the Python API stores them, (n, width), with a stride per argument (0 broadcasts one point).
"""

from __future__ import annotations

from sympy.printing.c import C99CodePrinter

from quadgen.codegen.common import ExactFloats, SmallPowers, StraightLine, function_context, header_lines
from quadgen.model import Model
from quadgen.render import render


class CPrinter(SmallPowers, ExactFloats, C99CodePrinter):
    """C99 with small integer powers as products, floats printed exactly."""


def context(model: Model, printer, code: dict[str, StraightLine]) -> dict:
    """The template context shared by the C-family templates (library and extension)."""
    functions = [function_context(code[fn.name], printer) for fn in model.functions]
    by_name = {fn["name"]: fn for fn in functions}
    return {
        "model": model,
        "prefix": model.name,
        "functions": functions,
        "f": by_name["f"],
        "regularity": by_name.get(model.regularity),
        "groups": {g: [(v.name, v.unit, v.description) for v in vs] for g, vs in model.groups.items()},
        "parameter_rules": [(i, v.name, v.unit, v.admits) for i, v in enumerate(model.groups["p"])],
        # The shortest text that reads back as the same float64, which C reads as a double too.
        "min_regularity": repr(float(model.min_regularity)),
        "rounding": repr(float(model.rounding)),
    }


def files(model: Model, code: dict[str, StraightLine]) -> dict[str, str]:
    shared = context(model, CPrinter(), code)
    out = {}
    for template, path in (("c/model.h.jinja", f"c/{model.name}.h"), ("c/model.c.jinja", f"c/{model.name}.c")):
        out[path] = render(template, header=header_lines(model, f"templates/{template}"), **shared)
    return out
