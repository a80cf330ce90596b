"""The JavaScript target: the model as one classic script, for browsers and Node alike.

The same straight-line code as every target (one CSE pass per function), printed by SymPy's
JavaScript printer; step is the same RK4 formula as the C library's, so that a browser and
`quadgen.load()` agree to rounding.
"""

from __future__ import annotations

import json

import sympy as sp
from sympy.printing.jscode import JavascriptCodePrinter

from quadgen.codegen.printing import ExactFloats, SmallPowers, header_lines, template_context
from quadgen.codegen.straight_line import StraightLine
from quadgen.model import Model
from quadgen.render import render

TEMPLATE = "javascript/model.js.jinja"


class JavaScriptPrinter(SmallPowers, ExactFloats, JavascriptCodePrinter):
    """JavaScript with small integer powers as products, as in C (SymPy's printer writes 1/x itself)."""

    ONE = "1"


def script(model: Model, code: dict[str, StraightLine] | None = None) -> str:
    """The model's script; the explorer carries a copy beside its page."""
    printer = JavaScriptPrinter()
    return render(TEMPLATE, header=header_lines(model, f"templates/{TEMPLATE}"), **template_context(model, printer, code),
                  min_regularity=printer.doprint(sp.Float(model.min_regularity)), rounding=printer.doprint(sp.Float(model.rounding)),
                  airframe=airframe_literal(model.airframe), wrapped=json.dumps(list(model.wrapped)))


def airframe_literal(airframe) -> str:
    """The airframe as a JavaScript literal (JSON, ASCII: no text of a user's file becomes code)."""
    if airframe is None:
        return "null"
    return json.dumps({"name": airframe.name, "description": airframe.description, "source": airframe.source,
                       "labels": [r.label for r in airframe.rotors],
                       "positions": [[float(c) for c in r.position] for r in airframe.rotors],
                       "spins": [int(r.spin) for r in airframe.rotors]}, ensure_ascii=True)


def files(model: Model, code: dict[str, StraightLine] | None = None) -> dict[str, str]:
    return {f"javascript/{model.name}.js": script(model, code)}
