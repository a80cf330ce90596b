"""Property: the symbolic A and B agree with central finite differences of f, far from hover too.

f is evaluated in 40-digit arithmetic (mpmath), so a step of 1e-12 leaves a truncation error near
1e-24 and a rounding error near 1e-28: far below the 1e-12 asked of the Jacobians.
"""

import math

import mpmath
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from derivation import quadrotor as q

DIGITS = 40
STEP = mpmath.mpf("1e-12")

angle = st.floats(-math.pi, math.pi)
rate = st.floats(-20, 20)
positive = st.floats(0.05, 5)


@st.composite
def points(draw):
    x = [draw(st.floats(-10, 10)) for _ in range(3)] + [draw(st.floats(-10, 10)) for _ in range(3)]
    x += [draw(angle), draw(angle.filter(lambda a: abs(math.cos(a)) > 0.1)), draw(angle)]
    x += [draw(rate) for _ in range(3)]
    u = [draw(st.floats(-1, 1)) for _ in range(3)] + [draw(st.floats(0, 40))]
    p = [draw(positive) for _ in range(8)]
    return x, u, p


_compiled = {}


def evaluate(model, name, x, u, p):
    if name not in _compiled:
        args = list(model.symbols("x")) + list(model.symbols("u")) + list(model.symbols("p"))
        _compiled[name] = sp.lambdify(args, model.function(name).expr, modules="mpmath")
    with mpmath.workdps(DIGITS):
        return mpmath.matrix(_compiled[name](*x, *u, *p))


def central_difference(model, x, u, p, wrt):
    with mpmath.workdps(DIGITS):
        point = {"x": [mpmath.mpf(v) for v in x], "u": [mpmath.mpf(v) for v in u]}
        columns = []
        for j in range(len(point[wrt])):
            plus = {k: list(v) for k, v in point.items()}
            minus = {k: list(v) for k, v in point.items()}
            plus[wrt][j] += STEP
            minus[wrt][j] -= STEP
            df = evaluate(model, "f", plus["x"], plus["u"], p) - evaluate(model, "f", minus["x"], minus["u"], p)
            columns.append(df / (2 * STEP))
        return columns


@settings(deadline=None)  # max_examples: the tier's Hypothesis profile (conftest)
@given(points())
def test_jacobians_match_finite_differences(model, point):
    x, u, p = point
    for name, wrt in (("A", "x"), ("B", "u")):
        exact = evaluate(model, name, x, u, p)
        for j, column in enumerate(central_difference(model, x, u, p, wrt)):
            for i in range(12):
                scale = 1 + abs(exact[i, j])
                assert abs(exact[i, j] - column[i]) <= 1e-12 * scale, (name, i, j, exact[i, j], column[i])
