"""The check of a derivation against published results: symbolically, and numerically at random points.

A `Claim` is one published result (an equation or matrix of the notes, with the LaTeX as printed);
it names the derived result it must equal. Each comparison gives a `Verdict`; a failing one names
the equation and shows both sides.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Iterable, Mapping

import sympy as sp

from quadgen.model import DerivationFailed, Model, Result

# Random points are drawn with a fixed seed: the check, and so the report, is deterministic.
SEED = 20261213
POINTS = 3
DIGITS = 30
TOLERANCE = sp.Float(10) ** (-(DIGITS - 8))


@dataclass(frozen=True)
class Claim:
    """One result the notes publish: where, their LaTeX as printed, and its SymPy reading.

    source: "notes" for what the notes print; "quadgen" for an identity of quadgen's own (what the
        model exports against the derivation's results, or a result the notes imply but do not
        print), whose `published` side is computed, not read.
    reading: how the `published` side was obtained from the notes, for the report.
    derived: for an identity, its derived side; otherwise the model's result named `key`.
    """

    key: str
    where: str
    latex: str
    published: sp.Matrix
    source: str = "notes"
    reading: str = "parsed from the notes' LaTeX"
    derived: sp.Matrix | None = None


@dataclass(frozen=True)
class Verdict:
    claim: Claim
    derived: sp.Matrix
    failures: tuple[str, ...]
    numeric_error: float

    @property
    def ok(self) -> bool:
        return not self.failures

    def explain(self) -> str:
        against = "the notes" if self.claim.derived is None else "the derivation's results"
        lines = [f"{self.claim.where} ({self.claim.key}): the {'derivation' if self.claim.derived is None else 'model'} disagrees with {against}"]
        lines += [f"  {failure}" for failure in self.failures]
        return "\n".join(lines)


class CheckFailed(Exception):
    """The derivation disagrees with the published results; the message names each equation, in
    the order the derivation reaches them. `stopped`: the step that could not be carried out."""

    def __init__(self, verdicts: Iterable[Verdict], stopped: Exception | None = None, passed: Iterable[str] = ()):
        self.verdicts, self.stopped = tuple(verdicts), stopped
        lines = [v.explain() for v in self.verdicts]
        if stopped is not None:
            before = f"; the results before it equal the notes ({', '.join(passed)})" if not lines and passed else ""
            lines.append(f"the derivation could not be carried out: {stopped}{before}")
        super().__init__("\n".join(lines))


def is_zero(expr: sp.Expr) -> bool:
    """True if `expr` simplifies to 0, trying the cheap simplifications first."""
    for simplification in (sp.expand, sp.trigsimp, sp.simplify):
        if simplification(expr) == 0:
            return True
    return False


def _sample(symbols: Iterable[sp.Symbol], rng: random.Random) -> dict[sp.Symbol, sp.Float]:
    point = {}
    for symbol in sorted(symbols, key=lambda s: s.name):
        low, high = (0.5, 2.0) if symbol.is_nonnegative else (-1.5, 1.5)
        point[symbol] = sp.Float(rng.uniform(low, high), DIGITS)
    return point


def numeric_error(derived: sp.Matrix, published: sp.Matrix) -> float:
    """Largest |derived − published| / (1 + |published|) over a few random points."""
    rng = random.Random(SEED)
    symbols = derived.free_symbols | published.free_symbols
    worst = 0.0
    for _ in range(POINTS):
        point = _sample(symbols, rng)
        for d, p in zip(derived, published):
            a, b = d.evalf(DIGITS, subs=point), p.evalf(DIGITS, subs=point)
            worst = max(worst, float(abs(a - b) / (1 + abs(b))))
    return worst


def compare(claim: Claim, derived: sp.Basic) -> Verdict:
    """Compare one claim with its derived twin, entry by entry; those read from the notes numerically too
    (an identity's two sides are both derived: simplifying their difference to zero proves it)."""
    derived = sp.Matrix(derived) if isinstance(derived, sp.MatrixBase) else sp.Matrix([derived])
    published = claim.published
    if derived.shape != published.shape:
        failure = f"shape: derived {derived.shape}, notes {published.shape}"
        return Verdict(claim, derived, (failure,), float("inf"))
    failures = []
    for i in range(derived.rows):
        for j in range(derived.cols):
            d, p = derived[i, j], published[i, j]
            if not is_zero(d - p):
                at = f"[{i + 1}, {j + 1}] " if derived.shape != (1, 1) else ""
                failures.append(f"{at}derived: {d}   {'notes' if claim.derived is None else 'expected'}: {p}")
    error = numeric_error(derived, published) if claim.derived is None else 0.0
    if error > TOLERANCE:
        failures.append(f"numerically: relative error {error:.3g} at random points")
    return Verdict(claim, derived, tuple(failures), error)


def in_derivation_order(results: Mapping[str, Result], claims: Iterable[Claim]) -> list[Claim]:
    """The notes' claims in the order the derivation reaches their results, then the identities."""
    order = {key: i for i, key in enumerate(results)}
    claims = list(claims)
    return sorted(claims, key=lambda c: (c.derived is not None, order.get(c.key, len(order)) if c.derived is None else 0))


def check(results: Mapping[str, Result], claims: Iterable[Claim]) -> list[Verdict]:
    """A verdict for every claim, in derivation order; a claim naming a result the model lacks is
    an error."""
    verdicts = []
    for claim in in_derivation_order(results, claims):
        if claim.derived is not None:
            verdicts.append(compare(claim, claim.derived))
            continue
        if claim.key not in results:
            raise KeyError(f"{claim.where}: the derivation has no result {claim.key!r}")
        verdicts.append(compare(claim, results[claim.key].expr))
    return verdicts


def require(model: Model, claims: Iterable[Claim]) -> list[Verdict]:
    """Check and raise `CheckFailed` naming every equation that disagrees."""
    verdicts = check(model.results, claims)
    failed = [v for v in verdicts if not v.ok]
    if failed:
        raise CheckFailed(failed)
    return verdicts


def require_partial(failure: DerivationFailed, claims: Iterable[Claim]) -> None:
    """For a derivation that stopped at a step: compare the results it reached with the notes and
    raise `CheckFailed` naming the first that differ, and the step that could not be carried out."""
    reached = [c for c in claims if c.derived is None and c.key in failure.results]
    verdicts = check(failure.results, reached)
    raise CheckFailed([v for v in verdicts if not v.ok], stopped=failure, passed=[v.claim.key for v in verdicts])
