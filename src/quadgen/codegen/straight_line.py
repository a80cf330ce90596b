"""One CSE pass per emitted function: straight-line code with readable temporaries and op counts.

Targets take any `Model`; this module turns one of its `Function`s into straight-line code
(temporaries, then outputs) that a printer of any language renders (`quadgen.codegen.printing`).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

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
