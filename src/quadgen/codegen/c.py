"""The C99 target: a header and a source file that need libm alone (no allocation, no globals).

Single-point functions take fixed-size arrays; batched ones take n points stored row-major as
the Python API stores them, (n, width), with a stride per argument (0 broadcasts one point).
What varies per model is rendered (`<model>.h`, `<model>.c`: the straight-line functions); what
is the same for every model, the RK4 step, its Jacobians and the rollout, is ordinary C written
once, templates/c/static/quadgen_rk4.h, copied as it is beside them and included by each model's
.c with macros naming its functions: a C user still compiles a model's one .c.
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter

from quadgen.codegen.printing import ExactFloats, SmallPowers, header_lines, template_context
from quadgen.codegen.straight_line import StraightLine
from quadgen.model import Model
from quadgen.render import TEMPLATES, render

# Copied as it is into generated/c/, the same for every model.
SHARED = "quadgen_rk4.h"


class CPrinter(SmallPowers, ExactFloats, C99CodePrinter):
    """C99 with small integer powers as products, floats printed exactly, and irrational numbers
    (√2 of a rotor at 45°, π) as the doubles nearest them: SymPy would write M_SQRT2 and M_PI,
    which C99 does not define."""

    def _print(self, expr, **settings):
        if isinstance(expr, sp.Expr) and expr.is_number and not expr.is_Rational and not expr.is_Float:
            return super()._print(sp.Float(expr.evalf(40), 40), **settings)
        return super()._print(expr, **settings)


def context(model: Model, printer, code: dict[str, StraightLine]) -> dict:
    """The template context shared by the C-family templates (library and extension): every
    target's, with the C prefix, f, A and B, and the singularity's constants as C reads them."""
    shared = template_context(model, printer, code)
    return {
        **shared,
        # quadgen_<model>_f ...: several models link into one program.
        "prefix": f"quadgen_{model.name}",
        "header_file": f"{model.name}.h",
        "module_name": f"_ext_{model.name}",
        "f": next(fn for fn in shared["functions"] if fn["name"] == "f"),
        # step_jacobians chains A and B through the RK4 stages, over A's nonzeros.
        "A": next(fn for fn in shared["functions"] if fn["name"] == "A"),
        "B": next(fn for fn in shared["functions"] if fn["name"] == "B"),
        # The shortest text that reads back as the same float64, which C reads as a double too.
        "min_regularity": repr(float(model.min_regularity)),
        "rounding": repr(float(model.rounding)),
    }


def files(model: Model, code: dict[str, StraightLine]) -> dict[str, str]:
    shared = context(model, CPrinter(), code)
    out = {}
    for template, path in (("c/model.h.jinja", f"c/{shared['header_file']}"), ("c/model.c.jinja", f"c/{model.name}.c")):
        out[path] = render(template, header=header_lines(model, f"templates/{template}"), **shared)
    out[f"c/{SHARED}"] = (TEMPLATES / "c" / "static" / SHARED).read_text(encoding="utf-8")
    return out
