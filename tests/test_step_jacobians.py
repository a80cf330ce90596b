"""step_jacobians, the derivatives of one RK4 step's next state with respect to x and u, in every
backend and the C library, against central differences of the step evaluated independently.

The reference: the RK4 step of the derivation's f (`reference.compiled`, SymPy's expressions
lambdified over mpmath), evaluated in 40-digit arithmetic at x ± h e_j and u ± h e_j, h = 1e-15
(1 + |x_j|) (or |u_j|), all of it in 40 digits: the central difference's truncation error is of
order h² (1e-30 of the third derivative) and its rounding 1e-40 of the step's terms over h
(~1e-24), both far below what is tested. The code under test chains A and B through the stages;
the reference never sees A, B or that chain.

The bound: |J − J_ref| ≤ 1e-10 · T + 1e-20, T the chain's term size: the magnitude idea of
`reference.magnitude` carried through the chain. With |A|ₘ and |B|ₘ the entries of A and B with
every operation made non-cancelling (`reference.compiled`'s magnitude) at the exact stage states,
plus what the rounding of a stage's state in float64 moves them by (`stage_sizes`), both in
units of the roundoff: T1 = |A1|ₘ, T_i = |A_i|ₘ (I + c_i dt T_(i-1)), and T = I + dt/6 (T1 + 2 T2
+ 2 T3 + T4) (for u: |B_i|ₘ added, no I). T bounds |J| entry by entry, and any float64
evaluation of the chain is within some roundoffs of T per entry (measured: at most 4, where
T ≥ 1e-6; `test_the_measured_error` prints it); 1e-10 leaves a million times that, and 1e-20
covers the central differences' own error (~1e-24) where T is tiny or 0. The step size is
chosen per batch so that dt |A| is about 1/2: there the chain's higher-order terms are large (the
test checks that the first-order I + dt A is far outside the bound), so a wrong stage shows.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import mpmath
import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, assume, given, settings

import quadgen
from quadgen.codegen import RUNTIME_BACKENDS
from quadgen.errors import ParamsError, SingularStateError
import reference
from reference import DIGITS, compiled, evaluate
from strategies import points

ROOT = Path(__file__).resolve().parents[1]
AIRFRAMES = ("plus", "x", "hexa")
RELATIVE, ABSOLUTE = 1e-10, 1e-20
COUNT = 3  # points per example, one batch
FRACTIONS, WEIGHTS = (0.0, 0.5, 0.5, 1.0), (1, 2, 2, 1)
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
ROUNDOFF = 2.0 ** -53
PRESETS = ("hummingbird", "crazyflie", "firefly")
# (implementation, "dx" or "du") -> the largest |J − J_ref| seen over its bound 1e-10 T + 1e-20,
# and in roundoffs of T (where T ≥ 1e-6)
WORST: dict[tuple[str, str], list[float]] = {}


def mp_step(x, u, dt, p):
    """One RK4 step in mpmath at the current precision, of the derivation's f (the same for every
    airframe): the next state and the four stages, (state, slope) each."""
    _, value, _ = compiled("f")
    stages, state = [], list(x)
    for fraction in FRACTIONS:
        if stages:
            state = [a + fraction * dt * b for a, b in zip(x, stages[-1][1])]
        stages.append((state, list(mpmath.matrix(value(*state, *u, *p)))))
    slopes = [k for _, k in stages]
    return [a + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4) for a, k1, k2, k3, k4 in zip(x, *slopes)], stages


def central_differences(X, U, h, P):
    """(dx, du) of the 40-digit step by central differences."""
    columns = []
    for which, point in ((0, X), (1, U)):
        for j in range(len(point)):
            delta = mpmath.mpf("1e-15") * (1 + abs(point[j]))
            ends = []
            for sign in (1, -1):
                moved = list(point)
                moved[j] += sign * delta
                ends.append(mp_step(*((moved, U) if which == 0 else (X, moved)), h, P)[0])
            columns.append([float((a - b) / (2 * delta)) for a, b in zip(*ends)])
    J = np.array(columns).T
    return J[:, :len(X)], J[:, len(X):]


def floats(values) -> np.ndarray:
    """mpmath numbers (a list, or a lambdified function's matrix) as float64, flat, row-major."""
    return np.array(mpmath.matrix(values).tolist(), dtype=float).ravel()


def stage_sizes(X, U, h, P, stages):
    """Per stage, the term sizes of A and B in units of the roundoff: their magnitudes, plus how
    far A and B move when the stage's state moves by its own rounding. float64 computes a stage's
    state within E roundoffs of the exact one: E = 0 at x (given), then |x| + 2 |c dt k| for the
    sum and product, plus c dt E(k) carried, where E(k) = |f|ₘ + |A|ₘ E at the stage before
    (`reference.step` carries the same). Near a zero of a sine whose argument is large (θ2 = 2π
    + δ), that moves A by far more than A's own rounding."""
    A, A_value, A_size = compiled("A")
    B, B_value, B_size = compiled("B")
    _, _, f_size = compiled("f")
    roundoff = mpmath.mpf(2) ** -53
    read = A.expr.free_symbols | B.expr.free_symbols
    inputs = [k for k, symbol in enumerate(reference.model().symbols("x")) if symbol in read]  # angles, rates
    n, m = len(X), len(U)
    sizes, error = [], np.zeros(n)
    for s, (fraction, (state, _)) in enumerate(zip(FRACTIONS, stages)):
        if s > 0:
            before, slope = stages[s - 1]
            A_before = floats(A_size(*before, *U, *P)).reshape(n, n)
            slope_error = floats(f_size(*before, *U, *P)) + A_before @ error
            step = fraction * float(h)
            error = np.abs(floats(X)) + 2 * np.abs(step * floats(slope)) + step * slope_error
        A_here, B_here = floats(A_value(*state, *U, *P)), floats(B_value(*state, *U, *P))
        moved_A, moved_B = np.zeros(n * n), np.zeros(n * m)
        for k in (k for k in inputs if error[k] > 0):
            moved = list(state)
            moved[k] += roundoff * mpmath.mpf(float(error[k]))
            # to first order E_k |dA/ds_k| roundoffs
            moved_A += np.abs(floats(A_value(*moved, *U, *P)) - A_here) / float(roundoff)
            moved_B += np.abs(floats(B_value(*moved, *U, *P)) - B_here) / float(roundoff)
        sizes.append((floats(A_size(*state, *U, *P)).reshape(n, n) + moved_A.reshape(n, n),
                      floats(B_size(*state, *U, *P)).reshape(n, m) + moved_B.reshape(n, m)))
    return sizes


def reference_jacobians(x, u, dt, p):
    """(dx, du) by central differences of the 40-digit step, and their term sizes (T_x, T_u)."""
    with mpmath.workdps(DIGITS):
        X, U, P = ([mpmath.mpf(float(v)) for v in a] for a in (x, u, p))
        h = mpmath.mpf(float(dt))
        dx, du = central_differences(X, U, h, P)
        sizes = stage_sizes(X, U, h, P, mp_step(X, U, h, P)[1])
    identity = np.eye(len(x))
    T_x, T_u = sizes[0]
    sum_x, sum_u = T_x.copy(), T_u.copy()
    for fraction, weight, (A_m, B_m) in zip(FRACTIONS[1:], WEIGHTS[1:], sizes[1:]):
        T_x, T_u = A_m @ (identity + fraction * dt * T_x), A_m @ (fraction * dt * T_u) + B_m
        sum_x, sum_u = sum_x + weight * T_x, sum_u + weight * T_u
    return dx, du, identity + dt / 6 * sum_x, dt / 6 * sum_u


def step_size(X, U, P):
    """dt with dt · max |A|ₘ = 1/2 at the batch's worst point (at most 0.02 s)."""
    largest = max(evaluate("A", x, u, p)[1].max() for x, u, p in zip(X, U, P))
    return float(min(0.02, 0.5 / largest))


def assert_within(implementation, where, which, actual, exact, size):
    """|actual − exact| ≤ 1e-10 T + 1e-20, the worst seen kept in WORST."""
    error = np.abs(np.asarray(actual) - exact)
    allowed = RELATIVE * size + ABSOLUTE
    large = size >= 1e-6  # where the central differences' own ~1e-24 is nothing beside a roundoff of T
    seen = WORST.setdefault((implementation, which), [0.0, 0.0])
    seen[0] = max(seen[0], float((error / allowed).max()))
    seen[1] = max(seen[1], float((error[large] / (ROUNDOFF * size[large])).max(initial=0.0)))
    bad = error > allowed
    assert not bad.any(), (f"{implementation} {which} {where}: {int(bad.sum())} entries off, first at "
                           f"{np.argwhere(bad)[0].tolist()}: got {np.asarray(actual)[bad][0]!r}, "
                           f"exact {exact[bad][0]!r}, allowed {allowed[bad][0]:.3g}")


@pytest.fixture(scope="module")
def models():
    """Every backend for every airframe: 12 models whose dynamics in u are the same."""
    return {(backend, airframe): quadgen.load(backend, airframe=airframe)
            for airframe in AIRFRAMES for backend in RUNTIME_BACKENDS}


LIBRARY_PROGRAM = """#include <stdio.h>
#include <string.h>
#include "plus.h"
#include "x.h"
#include "hexa.h"
#define MAX_POINTS 16
typedef void (*single)(const double *, const double *, double, const double *, double *, double *);
typedef void (*batch)(size_t, const double *, size_t, const double *, size_t, double, const double *, size_t, double *,
                      double *);
int main(void) {
    static double x[MAX_POINTS][12], u[MAX_POINTS][4], p[MAX_POINTS][8], dx[MAX_POINTS][144], du[MAX_POINTS][48];
    static double batch_dx[MAX_POINTS][144], batch_du[MAX_POINTS][48];
    const char *names[3] = {"plus", "x", "hexa"};
    const single singles[3] = {quadgen_plus_step_jacobians, quadgen_x_step_jacobians, quadgen_hexa_step_jacobians};
    const batch batches[3] = {quadgen_plus_step_jacobians_batch, quadgen_x_step_jacobians_batch,
                              quadgen_hexa_step_jacobians_batch};
    double dt;
    int n = 0;
    if (scanf("%lf", &dt) != 1) return 2;
    while (n < MAX_POINTS) {
        int read = 0;
        for (int i = 0; i < 12; ++i) read += scanf("%lf", &x[n][i]);
        for (int i = 0; i < 4; ++i) read += scanf("%lf", &u[n][i]);
        for (int i = 0; i < 8; ++i) read += scanf("%lf", &p[n][i]);
        if (read != 24) break;
        ++n;
    }
    for (int m = 0; m < 3; ++m) {
        batches[m]((size_t)n, &x[0][0], 12, &u[0][0], 4, dt, &p[0][0], 8, &batch_dx[0][0], &batch_du[0][0]);
        for (int k = 0; k < n; ++k) {
            singles[m](x[k], u[k], dt, p[k], dx[k], du[k]);
            printf("%s", names[m]);
            for (int i = 0; i < 144; ++i) printf(" %.17g", dx[k][i]);
            for (int i = 0; i < 48; ++i) printf(" %.17g", du[k][i]);
            printf("\\n");
        }
        if (memcmp(dx, batch_dx, sizeof(double) * 144 * (size_t)n) != 0
            || memcmp(du, batch_du, sizeof(double) * 48 * (size_t)n) != 0) {
            fprintf(stderr, "%s: the batched form differs from the single point's\\n", names[m]);
            return 1;
        }
    }
    return 0;
}
"""


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """A C program calling every model's quadgen_<model>_step_jacobians and its _batch form,
    compiled with the strict flags of tests/test_c.py."""
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    folder = tmp_path_factory.mktemp("jacobians")
    (folder / "jacobians.c").write_text(LIBRARY_PROGRAM)
    sources = [str(folder / "jacobians.c"), *(str(ROOT / f"generated/c/{m}.c") for m in AIRFRAMES)]
    done = subprocess.run(["gcc", *STRICT, "-O2", f"-I{ROOT / 'generated/c'}", *sources, "-lm", "-o",
                           str(folder / "jacobians")], capture_output=True, text=True)
    assert done.returncode == 0 and done.stderr == "", done.stderr

    def run(X, U, dt, P):
        text = f"{dt!r}\n" + "\n".join(" ".join(repr(float(v)) for v in np.concatenate(r)) for r in zip(X, U, P)) + "\n"
        ran = subprocess.run([str(folder / "jacobians")], input=text, capture_output=True, text=True)
        assert ran.returncode == 0, ran.stderr
        results = {}
        for line in ran.stdout.splitlines():
            name, *values = line.split()
            values = np.array([float(v) for v in values])
            results.setdefault(name, []).append((values[:144].reshape(12, 12), values[144:].reshape(12, 4)))
        return results

    return run


@pytest.mark.parametrize("parameters", ["drawn", "presets"])
@settings(max_examples=3, derandomize=True, deadline=None, phases=[Phase.explicit, Phase.generate],
          suppress_health_check=[HealthCheck.large_base_example, HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(batch=points(COUNT))
def test_every_backend_and_the_library_are_the_derivative_of_the_step(models, library, parameters, batch):
    """Random far-from-hover points (large angles and rates, |cos θ2| ≥ 0.05), one batch per
    example, with parameters drawn over orders of magnitude or the three presets', through the
    4 backends × 3 airframes and the C library of each airframe, against the central differences
    of the 40-digit step."""
    X, U, P, _ = batch
    if parameters == "presets":
        P = np.stack([quadgen.Params.preset(name).array for name in PRESETS])
    # far from hover: tilted by 0.2 rad or more, turning at 1 rad/s or more, under gravity
    assume((np.abs(X[:, 7:9]).max(axis=1) >= 0.2).all() and (np.abs(X[:, 9:]).max(axis=1) >= 1).all()
           and (P[:, 1] > 1).all())
    dt = step_size(X, U, P)
    references = [reference_jacobians(x, u, dt, p) for x, u, p in zip(X, U, P)]
    for (dx_ref, du_ref, T_x, T_u), x, u, p in zip(references, X, U, P):
        # The first-order step I + dt A is far outside the bound: the test sees the chain.
        A, _ = evaluate("A", x, u, p)
        assert (np.abs(np.eye(12) + dt * A - dx_ref) > 1e3 * (RELATIVE * T_x + ABSOLUTE)).any()
    results = {f"{backend} {airframe}": model.step_jacobians(X, U, dt, P)
               for (backend, airframe), model in models.items()}
    for airframe, values in library(X, U, dt, P).items():
        results[f"C library {airframe}"] = tuple(np.stack(r) for r in zip(*values))
    for implementation, (DX, DU) in results.items():
        assert DX.shape == (COUNT, 12, 12) and DU.shape == (COUNT, 12, 4), implementation
        for i, (dx_ref, du_ref, T_x, T_u) in enumerate(references):
            where = f"at point {i} (dt = {dt:.3g})"
            assert_within(implementation, where, "dx", DX[i], dx_ref, T_x)
            assert_within(implementation, where, "du", DU[i], du_ref, T_u)


def test_the_measured_error():
    """What the test above saw (run with -s to print it): every implementation measured, each
    within a few roundoffs of the term sizes (held to 1000 here), far inside the bound."""
    if not WORST:
        pytest.skip("reports what test_every_backend_and_the_library_are_the_derivative_of_the_step measured")
    print("\nstep_jacobians: the largest |J - J_ref|, over its bound 1e-10 T + 1e-20, and in roundoffs of T "
          "(where T >= 1e-6):")
    for (implementation, which), (of_bound, roundoffs) in sorted(WORST.items()):
        print(f"  {implementation:16s} {which}  {of_bound:.2e} of the bound, {roundoffs:6.1f} roundoffs of T")
    assert len(WORST) == 2 * 5 * len(AIRFRAMES)  # dx and du of 4 backends and the C library, per airframe
    assert max(roundoffs for _, roundoffs in WORST.values()) < 1e3


def batch_of(*arrays):
    """COUNT copies of each point: the shapes the JAX backend compiled for above, compiled once."""
    return [np.tile(np.asarray(a, dtype=float), (COUNT, 1)) for a in arrays]


@pytest.mark.parametrize("backend", RUNTIME_BACKENDS)
def test_at_hover_a_short_step_is_the_identity_plus_dt_A_and_dt_B(models, backend):
    """At hover, as dt → 0: dx → I + dt A and du → dt B with errors of order dt² (A, B from the
    derivation in 40 digits), and, exactly to rounding, what the physics says of one step: the
    position moves by dt v (∂q⁺/∂v = dt I), and the thrust u4, along body −z, changes v3 by −dt/m
    and q3 by −dt²/(2m) (RK4 integrates the constant acceleration exactly)."""
    model, p = models[backend, "plus"], quadgen.Params.preset("hummingbird")
    x, u = np.zeros(12), model.hover_input(p)
    A, _ = evaluate("A", x, u, p.array)
    B, _ = evaluate("B", x, u, p.array)
    residuals = []
    for dt in (1e-2, 1e-3, 1e-4):
        DX, DU = model.step_jacobians(*batch_of(x, u), dt, *batch_of(p.array))
        dx, du = DX[0], DU[0]
        np.testing.assert_allclose(dx[:3, 3:6], dt * np.eye(3), rtol=1e-14, atol=1e-18)
        np.testing.assert_allclose(du[5, 3], -dt / p.m, rtol=1e-14)
        np.testing.assert_allclose(du[2, 3], -dt ** 2 / (2 * p.m), rtol=1e-13)
        residuals.append(max(np.abs(dx - np.eye(12) - dt * A).max(), np.abs(du - dt * B).max()))
        assert residuals[-1] <= dt ** 2 * max(np.abs(A @ A).max(), np.abs(A @ B).max())
    # second order: ten times shorter, a hundred times smaller (to within rounding)
    assert residuals[1] < residuals[0] / 50 and residuals[2] < residuals[1] / 50


def test_the_extension_batches_broadcasts_and_threads():
    """Batched equals point by point (the same bits: a point is computed as a lane of a tile is),
    single points broadcast against batches, and a batch large enough for the thread pool gives
    what the numpy backend gives."""
    model, p = quadgen.vehicle("hummingbird")
    rng = np.random.default_rng(12)
    X = rng.uniform(-1, 1, (21, 12))
    U = model.hover_input(p) + rng.normal(scale=0.05, size=(21, 4))
    P = np.tile(p.array, (21, 1)) * rng.uniform(0.9, 1.1, (21, 8))
    DX, DU = model.step_jacobians(X, U, 0.01, P)
    for i in range(21):
        dx, du = model.step_jacobians(X[i], U[i], 0.01, P[i])
        np.testing.assert_array_equal(dx, DX[i])
        np.testing.assert_array_equal(du, DU[i])
    for args, shape in (((X[3], U, 0.01, p), 21), ((X, U[3], 0.01, p), 21), ((X[:1], U[3], 0.01, P[:1]), 1)):
        dx, du = model.step_jacobians(*args)
        assert dx.shape == (shape, 12, 12) and du.shape == (shape, 12, 4)
        for i in range(shape):
            one = model.step_jacobians(*(a[i] if isinstance(a, np.ndarray) and a.ndim == 2 else a for a in args))
            np.testing.assert_array_equal(dx[i], one[0])
            np.testing.assert_array_equal(du[i], one[1])
    many = rng.uniform(-1, 1, (5000, 12))  # several threads' worth (a thread takes at least 512)
    dx, du = model.step_jacobians(many, U[0], 0.01, p)
    ref_dx, ref_du = quadgen.load("numpy", airframe="plus").step_jacobians(many, U[0], 0.01, p)
    np.testing.assert_allclose(dx, ref_dx, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(du, ref_du, rtol=1e-12, atol=1e-14)
    for i in (0, 2047, 4999):
        np.testing.assert_array_equal(dx[i], model.step_jacobians(many[i], U[0], 0.01, p)[0])


def test_the_extension_writes_into_out_a_tuple_of_two():
    model, p = quadgen.vehicle("hummingbird")
    rng = np.random.default_rng(13)
    X, u = rng.uniform(-1, 1, (9, 12)), model.hover_input(p)
    expected = model.step_jacobians(X, u, 0.01, p)
    out = (np.empty((9, 12, 12)), np.empty((9, 12, 4)))
    returned = model.step_jacobians(X, u, 0.01, p, out=out)
    assert returned[0] is out[0] and returned[1] is out[1]
    np.testing.assert_array_equal(out[0], expected[0])
    np.testing.assert_array_equal(out[1], expected[1])
    # x a view into dx's out: the result is what it would be in fresh arrays
    buffer = np.zeros(9 * 144 + 9 * 12)
    buffer[9 * 144:] = X.ravel()
    shared = (buffer[:9 * 144].reshape(9, 12, 12), np.empty((9, 12, 4)))
    inside = buffer[9 * 144 - 5 * 12:9 * 144 + 4 * 12].reshape(9, 12)  # overlaps the end of dx's out
    copy = inside.copy()
    model.step_jacobians(inside, u, 0.01, p, out=shared)
    np.testing.assert_array_equal(shared[0], model.step_jacobians(copy, u, 0.01, p)[0])
    one = (np.empty((12, 12)), np.empty((12, 4)))
    model.step_jacobians(X[0], u, 0.01, p, out=one)
    np.testing.assert_array_equal(one[0], expected[0][0])


@pytest.fixture(scope="module")
def checked():
    """Each backend's checked step_jacobians (quadgen.backends), for the plus airframe."""
    return {backend: quadgen.backends.BACKENDS[backend]("plus")["step_jacobians"] for backend in RUNTIME_BACKENDS}


def test_bad_arguments_get_steps_rules_and_messages_in_every_backend(checked):
    p = quadgen.Params.preset("hummingbird").array
    hover, x = np.array([0.0, 0, 0, 6.67]), np.zeros(12)

    def raised(*args):
        """The type and message every backend raises for `args`, the same in each."""
        seen = []
        for function in checked.values():
            with pytest.raises((TypeError, ValueError)) as error:
                function(*args)
            seen.append((type(error.value), str(error.value)))
        assert all(s == seen[0] for s in seen[1:]), seen
        return seen[0]

    assert raised(x, hover, 0.01) == (
        TypeError, "step_jacobians(x, u, dt, p, min_regularity=0, out=None) takes 4 to 6 arguments, got 3")
    assert raised(x, hover, 0.01, p, 0.0, None, 1)[1].endswith("takes 4 to 6 arguments, got 7")
    assert raised(x, hover, np.nan, p)[1].startswith("dt:")
    assert raised(np.zeros(11), hover, 0.01, p)[1].startswith("x:")
    assert raised(x, np.zeros((2, 4)), 0.01, np.tile(p, (3, 1)))[1] == "u has 2 points but p has 3"
    assert raised(x, hover, 0.01, p, -1.0) == (ValueError, "min_regularity: must be >= 0, got -1.0")
    bad = p.copy()
    bad[0] = -1.0
    kind, text = raised(x, hover, 0.01, bad)
    assert kind is ParamsError and text.startswith("p: m must be > 0")
    assert raised(x, hover, 0.01, p, 0.0, np.empty((12, 12))) == (
        TypeError, "out: expected a tuple of 2 float64 arrays, got numpy.ndarray")
    kind, text = raised(x, hover, 0.01, p, 0.0, (np.empty((12, 12)), np.empty((12, 3))))
    assert kind is ValueError
    assert text.startswith("out: expected a writable C-contiguous float64 array of shape (12, 4),")


def test_gimbal_lock_is_refused_at_x_as_step_refuses_it(models):
    """The guard is at x alone, as step's: the message is step's with the function's name."""
    p = quadgen.Params.preset("hummingbird")
    X = np.zeros((COUNT, 12))
    X[2, 7] = np.pi / 2 - 3e-7  # |cos θ2| = 3e-7 < 1e-6
    U, P = batch_of([0.0, 0, 0, 6.67], p.array)
    for backend in RUNTIME_BACKENDS:
        model = models[backend, "plus"]
        with pytest.raises(SingularStateError) as jacobians:
            model.step_jacobians(X, U, 0.01, P)
        with pytest.raises(SingularStateError) as step:
            model.step(X, U, 0.01, P)
        assert str(jacobians.value) == str(step.value).replace("step:", "step_jacobians:", 1), backend
        assert jacobians.value.point == 2
    dx, _ = quadgen.load(min_regularity=0).step_jacobians(X, U, 0.01, P)  # the guard off: it computes
    assert np.isfinite(dx[:2]).all()


def test_casadis_function_takes_symbols_and_serves_in_opti(models):
    """The CasADi Function on MX symbols, and inside an Opti problem: the input change δu that the
    linearized step x⁺ + (dx⁺/du) δu maps to the state a known change δ* reaches, found by IPOPT
    through step_jacobians's derivatives of a parameter ū, is δ* to second order."""
    import casadi

    functions = models["casadi", "plus"].functions
    jacobians = functions["step_jacobians"]
    assert jacobians.name_in() == ["x", "u", "dt", "p"] and jacobians.name_out() == ["dx_next_dx", "dx_next_du"]
    p = quadgen.Params.preset("hummingbird").array
    rng = np.random.default_rng(14)
    x0, u0, dt = rng.uniform(-0.5, 0.5, 12), np.array([0.01, -0.02, 0.005, 7.0]), 0.01
    x, u = casadi.MX.sym("x", 12), casadi.MX.sym("u", 4)
    symbolic = casadi.Function("symbolic", [x, u], list(jacobians(x, u, dt, p)))
    for got, want in zip(symbolic(x0, u0), models["numpy", "plus"].step_jacobians(x0, u0, dt, p)):
        np.testing.assert_allclose(np.array(got), want, rtol=1e-13, atol=1e-15)

    opti = casadi.Opti()
    change, nominal = opti.variable(4), opti.parameter(4)
    opti.set_value(nominal, u0)
    wanted = np.array([2e-5, -1e-5, 1e-5, 1e-3])
    target = models["extension", "plus"].step(x0, u0 + wanted, dt, p)
    _, du = jacobians(x0, nominal, dt, p)
    opti.minimize(casadi.sumsqr(functions["step"](x0, nominal, dt, p) + casadi.mtimes(du, change) - target))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    found = np.array(opti.solve().value(change)).ravel()
    np.testing.assert_allclose(found, wanted, rtol=1e-4)


def test_jax_step_jacobians_jits_and_vmaps(models):
    """The generated JAX function, pure, under jit and vmap (one point per lane, u and p shared)
    gives the backend's result (the same function, broadcast over the batch)."""
    import jax

    function = models["jax", "plus"].functions["step_jacobians"]
    p = quadgen.Params.preset("crazyflie").array
    rng = np.random.default_rng(15)
    X = rng.uniform(-1, 1, (COUNT, 12))
    u = np.array([1e-5, -2e-5, 3e-6, 0.3])
    with jax.enable_x64(True):
        dx, du = jax.jit(jax.vmap(function, in_axes=(0, None, None, None)))(X, u, 0.01, p)
    backend = models["jax", "plus"].step_jacobians(X, u, 0.01, p)
    np.testing.assert_allclose(np.asarray(dx), backend[0], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(np.asarray(du), backend[1], rtol=1e-14, atol=1e-15)
