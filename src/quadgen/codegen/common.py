"""What every target shares: one CSE pass per emitted function, readable temporaries, op counts.

Backends take any `Model`; this module turns one of its `Function`s into straight-line code
(temporaries, then outputs) that a printer of any language renders.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp
from sympy.printing.precedence import precedence

from quadgen.model import Function, Model


@dataclass(frozen=True)
class Argument:
    """One input array of a generated function: its name, width and the symbols it carries."""

    name: str
    symbols: tuple[sp.Symbol, ...]

    @property
    def width(self) -> int:
        return len(self.symbols)


@dataclass(frozen=True)
class StraightLine:
    """A function as straight-line code: temporaries in order, then one expression per output.

    `domain` holds the function's domain conditions (each must be ≥ 0), over the same temporaries.
    """

    function: Function
    arguments: tuple[Argument, ...]
    temporaries: tuple[tuple[sp.Symbol, sp.Expr], ...]
    outputs: tuple[sp.Expr, ...]
    domain: tuple[sp.Expr, ...]
    rows: int
    cols: int
    operations: int

    @property
    def size(self) -> int:
        return self.rows * self.cols

    def used(self, argument: Argument) -> list[tuple[int, sp.Symbol]]:
        expressions = [*self.outputs, *self.domain, *(e for _, e in self.temporaries)]
        free = set().union(*(e.free_symbols for e in expressions))
        return [(i, s) for i, s in enumerate(argument.symbols) if s in free]

    def nonzeros(self) -> list[tuple[int, sp.Expr]]:
        """(flat row-major index, expression) of the outputs that are not identically zero."""
        return [(i, e) for i, e in enumerate(self.outputs) if e != 0]


def arguments(model: Model, function: Function) -> tuple[Argument, ...]:
    return tuple(Argument(group, model.symbols(group)) for group in function.args)


def _readable_names(replacements, model: Model):
    """Name CSE temporaries that hold sin or cos of a variable sin_<name>, cos_<name>; number the
    others t0, t1, … in order."""
    taken = {v.name for group in model.groups.values() for v in group}
    renames, count = {}, 0
    for temporary, value in replacements:
        name = f"{type(value).__name__}_{value.args[0].name}" if (
            isinstance(value, (sp.sin, sp.cos)) and value.args[0].is_Symbol) else None
        while name is None or name in taken:
            name, count = f"t{count}", count + 1
        taken.add(name)
        renames[temporary] = sp.Symbol(name, real=True)
    return renames


def straight_line(model: Model, function: Function) -> StraightLine:
    """One CSE pass over every entry of `function` (row-major), with a fixed temporary naming."""
    entries = [*function.expr, *function.domain]
    replacements, reduced = sp.cse(entries, symbols=sp.numbered_symbols("_cse", real=True), order="canonical")
    renames = _readable_names(replacements, model)
    temporaries = tuple((renames[t], v.xreplace(renames)) for t, v in replacements)
    reduced = [e.xreplace(renames) for e in reduced]
    operations = sum(sp.count_ops(e) for e in [*(v for _, v in temporaries), *reduced])
    rows, cols = function.expr.shape
    size = rows * cols
    return StraightLine(function, arguments(model, function), temporaries, tuple(reduced[:size]),
                        tuple(reduced[size:]), rows, cols, operations)


class ExactFloats:
    """Printer mixin: a float constant as the shortest text that reads back as the same float64
    (Python's repr, which no locale changes); SymPy's printers would round some to 15 digits."""

    def _print_Float(self, expr):
        value = float(expr)
        if not math.isfinite(value):
            raise ValueError(f"cannot print the non-finite constant {expr} into generated code")
        return repr(value)


class SmallPowers:
    """Printer mixin for C-like languages: x², x³ as products and x⁻², x⁻³ as the reciprocal of the
    product (exact, and what a reader expects); any other power as the language's printer has it
    (1/x, sqrt, pow). `ONE` is the numerator of a reciprocal as the language's code writes it."""

    ONE = "1.0"

    def _print_Pow(self, expr):
        base, exponent = expr.args
        if exponent.is_Integer and 2 <= abs(exponent) <= 3:
            product = "*".join([self.parenthesize(base, precedence(expr))] * abs(int(exponent)))
            return product if exponent > 0 else f"{self.ONE}/({product})"
        return super()._print_Pow(expr)


def function_context(code: StraightLine, printer) -> dict:
    """What a template needs of one function: its arguments, the inputs it reads, and its code as
    `printer` prints it (temporaries, every output, the nonzero ones with their row and column,
    and any domain conditions)."""
    return {
        "name": code.function.name,
        "doc": code.function.doc,
        "output": code.function.output,
        "rows": code.rows,
        "cols": code.cols,
        "size": code.size,
        "operations": code.operations,
        "args": [{"name": a.name, "width": a.width} for a in code.arguments],
        "unpack": [(s.name, a.name, i) for a in code.arguments for i, s in code.used(a)],
        "unused": [a.name for a in code.arguments if not code.used(a)],
        "temporaries": [(t.name, printer.doprint(v)) for t, v in code.temporaries],
        "outputs": [printer.doprint(e) for e in code.outputs],
        "nonzeros": [(i // code.cols, i % code.cols, printer.doprint(e)) for i, e in code.nonzeros()],
        "domain": [printer.doprint(e) for e in code.domain],
    }


def header_lines(model: Model, template: str) -> list[str]:
    """The preamble every generated file carries: what made it and from what; no dates or versions."""
    return [
        f"Generated by quadgen from {model.source}, with {template}.",
        "Do not edit: change the derivation or the template and run `make generate`.",
    ]
