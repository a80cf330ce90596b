"""An independent reference for the generated targets: the SymPy expressions of the derivation,
evaluated in 40-digit arithmetic (mpmath), and the size of the terms that make up each entry.

The tolerance the targets must meet is |a − b| ≤ 1e-12 · (|b| + magnitude) (plus float64's
smallest normal number, below which precision is lost to underflow), where magnitude is
the expression evaluated with every operation made non-cancelling (sums of absolute values,
products of absolute values): the rounding of any float64 evaluation scales with it.

Arithmetic that flushes subnormal numbers to zero (XLA's on CPU, so JAX's) may move any value
below the smallest normal number to 0: an absolute error of up to that number at every operation,
which the operations after it multiply. `flushing` and `step_flushing` bound what that can add.
"""

from __future__ import annotations

import functools

import mpmath
import numpy as np
import sympy as sp

from derivation.quadrotor import derive
from quadgen import airframe as airframes

DIGITS = 40
RELATIVE = 1e-12
# Results below float64's normal range lose relative precision whatever computes them.
UNDERFLOW = np.finfo(np.float64).tiny


@functools.lru_cache(maxsize=None)
def model(airframe: str = "plus"):
    """The derivation for a built-in airframe (f, A, B are the same for all; the mixer is its own)."""
    return derive(airframes.builtin(airframe))


def magnitude(expr: sp.Expr) -> sp.Expr:
    """An upper bound of the terms of `expr`: Σ|terms| for sums, Π|factors| for products."""
    if expr.is_Number or expr.is_Symbol:
        return sp.Abs(expr)
    if expr.is_Add:
        return sp.Add(*(magnitude(a) for a in expr.args))
    if expr.is_Mul:
        return sp.Mul(*(magnitude(a) for a in expr.args))
    if expr.is_Pow:
        return sp.Abs(expr.base) ** expr.exp if expr.exp.is_negative else magnitude(expr.base) ** expr.exp
    return sp.Abs(expr)


def cofactors(expr: sp.Expr) -> sp.Expr:
    """An upper bound of |expr| and of how much an absolute error in any one intermediate value
    of it can grow by the result: the magnitude with every factor taken at least 1 (sin and cos,
    and their slopes, are at most 1)."""
    one = sp.Integer(1)
    if expr.is_Number or expr.is_Symbol:
        return sp.Max(one, sp.Abs(expr))
    if expr.is_Add:
        return sp.Add(*(cofactors(a) for a in expr.args))
    if expr.is_Mul:
        return sp.Mul(*(cofactors(a) for a in expr.args))
    if expr.is_Pow and expr.exp.is_negative:
        return sp.Max(one, sp.Abs(expr.base) ** expr.exp)  # no denominator here is ever flushed
    if expr.is_Pow:
        return sp.Abs(expr.exp) * cofactors(expr.base) ** expr.exp  # x² moves by 2|x| δ
    return sp.Max(one, sp.Abs(expr))


def flush_bound(expr: sp.Expr) -> sp.Expr:
    """The flushes' first-order error: at most UNDERFLOW at each node of the expression tree,
    each grown by at most `cofactors(expr)`."""
    return UNDERFLOW * sum(1 for _ in sp.preorder_traversal(expr)) * cofactors(expr)


@functools.lru_cache(maxsize=None)
def compiled(name: str, airframe: str = "plus"):
    fn = model(airframe).function(name)
    args = [s for group in fn.args for s in model(airframe).symbols(group)]
    value = sp.lambdify(args, fn.expr, modules="mpmath")
    size = sp.lambdify(args, fn.expr.applyfunc(magnitude), modules="mpmath")
    return fn, value, size


def evaluate(name: str, *arrays, airframe: str = "plus") -> tuple[np.ndarray, np.ndarray]:
    """(value, magnitude) of model function `name` at one point, as float64 of the exact values."""
    fn, value, size = compiled(name, airframe)
    flat = [mpmath.mpf(float(v)) for a in arrays for v in np.ravel(a)]
    with mpmath.workdps(DIGITS):
        exact = np.array(mpmath.matrix(value(*flat)).tolist(), dtype=float)
        bound = np.array(mpmath.matrix(size(*flat)).tolist(), dtype=float)
    shape = (fn.expr.rows,) if fn.expr.cols == 1 else fn.expr.shape
    return exact.reshape(shape), bound.reshape(shape)


@functools.lru_cache(maxsize=None)
def flushed(name: str, airframe: str = "plus"):
    fn = model(airframe).function(name)
    args = [s for group in fn.args for s in model(airframe).symbols(group)]
    return sp.lambdify(args, fn.expr.applyfunc(flush_bound), modules="numpy")


def flushing(name: str, *arrays, airframe: str = "plus") -> np.ndarray:
    """What flushing subnormal numbers to zero may add to the error of each entry of `name`."""
    fn = model(airframe).function(name)
    bound = np.array(flushed(name, airframe)(*(float(v) for a in arrays for v in np.ravel(a))), dtype=float)
    return bound.reshape((fn.expr.rows,) if fn.expr.cols == 1 else fn.expr.shape)


def step_flushing(x, u, dt, p) -> np.ndarray:
    """`flushing` through one RK4 step: each stage's own, plus the flushes of its state (three
    operations, and the previous stage's error) through |A|, plus 16 for the operations that
    combine the stages. In float64: a bound needs no more."""
    _, value, _ = compiled("f")
    A_size = jacobian_size()
    x, u, p = (np.asarray(a, dtype=float) for a in (x, u, p))
    k, errors = None, []
    for fraction in (0.0, 0.5, 0.5, 1.0):
        state = x if k is None else x + fraction * dt * k
        carried = np.zeros(len(x)) if k is None else 3 * UNDERFLOW + fraction * dt * errors[-1]
        k = np.array([float(v) for v in mpmath.matrix(value(*state, *u, *p))])
        errors.append(flushing("f", state, u, p) + np.asarray(A_size(*state, *u, *p), dtype=float) @ carried)
    return 16 * UNDERFLOW + dt / 6 * (errors[0] + 2 * errors[1] + 2 * errors[2] + errors[3])


@functools.lru_cache(maxsize=None)
def jacobian_size():
    """|A| bounded entry by entry, in float64 (a bound needs no more)."""
    fn = model().function("A")
    args = [s for group in fn.args for s in model().symbols(group)]
    return sp.lambdify(args, fn.expr.applyfunc(magnitude), modules="numpy")


def step(x, u, dt, p) -> tuple[np.ndarray, np.ndarray]:
    """One RK4 step in 40 digits, and its magnitude: a first-order bound of float64 rounding,
    in units of the unit roundoff, carried through the four stages. Stage i's state s carries
    E(s) from the previous stages, and its derivative k = f(s) then carries the magnitude of f at
    s plus |A(s)|·E(s), the state's error seen through f."""
    _, value, size = compiled("f")
    A_size = jacobian_size()
    floats = lambda values: np.array([float(v) for v in values])  # noqa: E731
    with mpmath.workdps(DIGITS):
        X = [mpmath.mpf(float(v)) for v in x]
        U = [mpmath.mpf(float(v)) for v in u]
        P = [mpmath.mpf(float(v)) for v in p]
        h = mpmath.mpf(float(dt))
        stages, errors, state, error = [], [], X, np.zeros(len(X))
        for fraction in (None, 0.5, 0.5, 1.0):
            if fraction is not None:
                state = [a + fraction * h * b for a, b in zip(X, stages[-1])]
                error = np.abs(floats(state)) + fraction * dt * errors[-1]
            k = list(mpmath.matrix(value(*state, *U, *P)))
            propagated = np.asarray(A_size(*floats(state), *map(float, u), *map(float, p)), dtype=float) @ error
            stages.append(k)
            errors.append(floats(mpmath.matrix(size(*state, *U, *P))) + propagated)
        k1, k2, k3, k4 = stages
        nxt = [a + h / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(X, k1, k2, k3, k4)]
        combined = sum(np.abs(floats(k)) for k in stages)
        bound = np.abs(floats(X)) + dt * (combined + (errors[0] + 2 * errors[1] + 2 * errors[2] + errors[3]) / 6)
        return floats(nxt), bound


def assert_close(actual, exact, bound, what: str, flush=0.0) -> None:
    """`flush`: what flushing subnormals may add (`flushing`, `step_flushing`), for arithmetic that does."""
    actual = np.asarray(actual)
    allowed = RELATIVE * (np.abs(exact) + bound) + UNDERFLOW + flush
    bad = np.abs(actual - exact) > allowed
    assert not bad.any(), (
        f"{what}: {int(bad.sum())} entries off, first at {np.argwhere(bad)[0].tolist()}: "
        f"got {actual[bad][0]!r}, exact {exact[bad][0]!r}, allowed {allowed[bad][0]:.3g}"
    )
