"""Reading published LaTeX into SymPy, one equation or matrix cell at a time.

SymPy's LaTeX parser (ANTLR backend) does the parsing (in ANTLR's two-stage mode, see
`parse_two_stage`). This module only splits environments into
their pieces, guards against the parser's known pitfalls, and maps the parsed names onto a model's
symbols:

- a subscripted name directly before "(" parses as a function call: `w_3(J_3 - J_2)` becomes
  w₃ applied to (J₃ − J₂). An explicit `\\cdot` is inserted there.
- `\\overline{x}` (the notes' nominal value x̄) parses as conjugate(x); it is read as the name
  x + "bar" instead, so that a symbol map can tell x̄ from x.

The ANTLR parser takes about 25 ms a call and more while it warms up, so parses are remembered on
disk (`.cache/latex-parses.json` in the checkout, ignored by git) under a key of the text, this
module's source and the SymPy and ANTLR versions: a changed text or parser is parsed anew. Where
nothing is remembered yet (a fresh clone), `read_ahead` parses the texts in a second process
while this one derives and generates code.
"""

from __future__ import annotations

import atexit
import functools
import hashlib
import json
import multiprocessing
import re
from importlib import metadata
from pathlib import Path
from typing import Callable, Mapping

import sympy as sp
from sympy.core.function import AppliedUndef

_CALL_PITFALL = re.compile(r"(_\{?[0-9A-Za-z]+\}?)\s*\(")


class LatexError(ValueError):
    """A published expression that could not be read, with the text that failed."""


CACHE = Path(__file__).resolve().parents[2] / ".cache" / "latex-parses.json"


@functools.lru_cache(maxsize=None)
def _parser_version() -> str:
    parts = [Path(__file__).read_bytes(), sp.__version__.encode(), metadata.version("antlr4-python3-runtime").encode()]
    return hashlib.sha256(b"\0".join(parts)).hexdigest()[:16]


@functools.lru_cache(maxsize=None)
def _disk() -> dict[str, str]:
    try:
        stored = json.loads(CACHE.read_text())
    except (OSError, ValueError):
        return {}
    return stored.get("entries", {}) if stored.get("parser") == _parser_version() else {}


def _save() -> None:
    try:
        CACHE.parent.mkdir(exist_ok=True)
        temporary = CACHE.with_suffix(".tmp")
        temporary.write_text(json.dumps({"parser": _parser_version(), "entries": _disk()}, sort_keys=True))
        temporary.replace(CACHE)
    except OSError:
        pass  # a read-only checkout parses every time


@functools.lru_cache(maxsize=None)
def _save_at_exit() -> None:
    atexit.register(_save)  # once, when the first new parse arrives


def _remember(text: str, expr: sp.Basic) -> None:
    _save_at_exit()
    _disk()[text] = sp.srepr(expr)


def parse_two_stage(text: str) -> sp.Basic:
    """SymPy's ANTLR parse of `text` in ANTLR's two-stage mode: SLL prediction first, which
    either gives the parse LL prediction gives or a syntax error, then the parse as SymPy makes
    it (LL) where SLL failed. SLL caches its decisions better: half the time on the notes.
    SymPy does not expose the mode, so its parser class is swapped for the call."""
    from antlr4.atn.PredictionMode import PredictionMode
    from sympy.parsing.latex import LaTeXParsingError, parse_latex
    from sympy.parsing.latex import _parse_latex_antlr as frontend

    parser = frontend.LaTeXParser

    class SLLParser(parser):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self._interp.predictionMode = PredictionMode.SLL

    frontend.LaTeXParser = SLLParser
    try:
        return parse_latex(text)
    except LaTeXParsingError:
        pass
    finally:
        frontend.LaTeXParser = parser
    return parse_latex(text)


@functools.lru_cache(maxsize=None)
def _parse_cached(text: str) -> sp.Basic:
    if text in _disk():
        return sp.sympify(_disk()[text], locals={"Symbol": sp.Symbol})
    expr = parse_two_stage(_CALL_PITFALL.sub(r"\1 \\cdot (", text))
    _remember(text, expr)
    return expr


def _parse_into_cache(texts: list[str]) -> None:
    for text in texts:
        try:
            _parse_cached(text)
        except Exception:  # noqa: BLE001 - the reader parses it again and reports it with its place
            pass
    _save()  # a forked process leaves without running atexit


def read_ahead(texts: list[str]) -> Callable[[], None]:
    """Start parsing `texts` (those not remembered yet) into the disk cache in a forked process;
    return the function that waits for it and makes this process read the cache anew. Where
    processes cannot be forked, or the cache cannot be written, the texts are parsed when read,
    as without it."""
    pending = [text for text in (t.strip() for t in texts) if text and text not in _disk()]
    if not pending or "fork" not in multiprocessing.get_all_start_methods():
        return lambda: None
    reader = multiprocessing.get_context("fork").Process(target=_parse_into_cache, args=(pending,), daemon=True)
    reader.start()

    def wait() -> None:
        reader.join()
        _disk.cache_clear()
        _parse_cached.cache_clear()

    return wait


def normalized_name(name: str) -> str:
    """The letters and digits of a symbol's name: `\\sigma_{4}`, `sigma_4` and `sigma4` agree."""
    return re.sub(r"[\\{}_ ]", "", name)


def parse(text: str, symbols: Mapping[str, sp.Basic], where: str) -> sp.Expr:
    """Parse one expression and replace its names by `symbols` (keyed by `normalized_name`).

    A name the map does not know is an error naming `where`, never a silently new symbol.
    """
    text = text.strip()
    if not text:
        raise LatexError(f"{where}: empty expression")
    try:
        expr = _parse_cached(text)
    except Exception as error:  # the parser raises its own LaTeXParsingError and ANTLR errors
        raise LatexError(f"{where}: cannot parse {text!r}: {error}") from error
    expr = expr.replace(
        lambda e: isinstance(e, sp.conjugate) and e.args[0].is_Symbol,
        lambda e: sp.Symbol(e.args[0].name + "bar"),
    )
    replacements = {}
    for symbol in expr.free_symbols:
        key = normalized_name(symbol.name)
        if key not in symbols:
            raise LatexError(f"{where}: unknown symbol {symbol.name!r} in {text!r}")
        replacements[symbol] = symbols[key]
    if expr.atoms(AppliedUndef):
        raise LatexError(f"{where}: {text!r} parsed as a function call: {expr}")
    return expr.xreplace(replacements)


def environment_body(text: str, name: str) -> str:
    """The inside of \\begin{name} … \\end{name}."""
    match = re.search(rf"\\begin\{{{name}\}}(.*)\\end\{{{name}\}}", text, re.S)
    if not match:
        raise LatexError(f"no {name} environment in {text[:60]!r}")
    return match.group(1)


def rows(body: str) -> list[str]:
    """Rows of a LaTeX table body split at `\\\\`, without the empty ones after a final `\\\\`."""
    parts = [part.strip() for part in re.split(r"\\\\", body)]
    return [part for part in parts if part]


def matrix_cells(text: str) -> list[list[str]]:
    """The cells of a bmatrix, row by row. A trailing `&` (an empty last cell) is dropped."""
    table = []
    for row in rows(environment_body(text, "bmatrix")):
        cells = [cell.strip() for cell in row.split("&")]
        while cells and not cells[-1]:
            cells.pop()
        table.append(cells)
    return table


def parse_matrix(text: str, symbols: Mapping[str, sp.Basic], where: str) -> sp.Matrix:
    """Parse a bmatrix cell by cell; ragged rows are an error."""
    table = matrix_cells(text)
    widths = {len(row) for row in table}
    if len(widths) != 1:
        raise LatexError(f"{where}: rows of different lengths {sorted(widths)}")
    return sp.Matrix(
        [[parse(cell, symbols, f"{where}, row {i + 1}, column {j + 1}") for j, cell in enumerate(row)]
         for i, row in enumerate(table)]
    )


def aligned_equations(body: str) -> list[tuple[str, str]]:
    """(left, right) LaTeX of each `left &= right` row of an align body."""
    pairs = []
    for row in rows(body):
        if "&=" not in row:
            raise LatexError(f"align row without '&=': {row!r}")
        left, right = row.split("&=", 1)
        pairs.append((left.strip(), right.strip()))
    return pairs
