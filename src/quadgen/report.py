"""The derivation report: each derived result beside the notes' equation, the verdicts, the errata.

Markdown with LaTeX in `$$` blocks, which GitHub renders; the companion a student reads next to
the notes. Rendered from `templates/report/derivation.md.jinja`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import sympy as sp

from quadgen.check import Verdict
from quadgen.linearize import deviation
from quadgen.model import Model
from quadgen.render import render

TEMPLATE = "report/derivation.md.jinja"


@dataclass(frozen=True)
class Entry:
    """One derived result as the report shows it, with the notes' twin where they print one."""

    key: str
    section: str
    title: str
    derived: str
    verdicts: tuple[Verdict, ...]


def latex_printer(model: Model):
    """sympy.latex in the notes' notation: δx as δ x_i (SymPy would print δ_{x_i}), and cos, sin
    of a numbered angle θi as c_i, s_i."""
    names = {deviation(v.symbol): rf"\delta {sp.latex(v.symbol)}" for g in ("x", "u") for v in model.groups[g]}
    shorthand = {}
    for v in model.groups["x"]:
        if v.unit == "rad" and v.name[-1].isdigit():
            shorthand[sp.cos(v.symbol)] = sp.Symbol(f"c_{v.name[-1]}")
            shorthand[sp.sin(v.symbol)] = sp.Symbol(f"s_{v.name[-1]}")
    return lambda expr: sp.latex(expr.xreplace(shorthand), symbol_names=names, mat_delim="(")


def display(latex: str) -> str:
    """The notes' LaTeX made renderable alone: align rows go into an aligned block."""
    latex = latex.strip().rstrip("\\").strip()
    return rf"\begin{{aligned}} {latex} \end{{aligned}}" if "&" in latex.split("bmatrix")[0] else latex


def entries(model: Model, verdicts: Sequence[Verdict]) -> list[Entry]:
    to_latex = latex_printer(model)
    by_key: dict[str, list[Verdict]] = {}
    for verdict in verdicts:
        if verdict.claim.derived is None:  # the identities have a table of their own
            by_key.setdefault(verdict.claim.key, []).append(verdict)
    return [
        Entry(key, r.section, r.title, to_latex(r.expr), tuple(by_key.get(key, ())))
        for key, r in model.results.items()
    ]


def report(model: Model, verdicts: Sequence[Verdict], errata: Sequence[dict]) -> str:
    return render(
        TEMPLATE,
        model=model,
        entries=entries(model, verdicts),
        verdicts=verdicts,
        errata=errata,
        display=display,
    )
