"""Every generated target against the derivation: the SymPy expressions in 40-digit arithmetic.

At 60 examples of 20 points each (1200 points) per backend, with large angles and rates, away
from gimbal lock (|cos θ2| ≥ 0.05); the singular zone is tested on its own below. Batched results
must equal point-by-point ones, and per-point parameters must equal a loop over them.
"""

from importlib import import_module

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import quadgen
from reference import assert_close, evaluate, flushing, step, step_flushing
from strategies import points
from quadgen.codegen import RUNTIME_BACKENDS

BACKENDS = RUNTIME_BACKENDS  # every target that has a runtime backend
# XLA's CPU runtime flushes subnormal numbers to zero (by design: jax-ml/jax#16200), which moves a
# result by at most what `reference.flushing` allows; the others keep IEEE's gradual underflow.
FLUSHES_SUBNORMALS = {"jax"}
COUNT = 20
# One example is a whole batch of points: large by design.
BATCHES = [HealthCheck.large_base_example, HealthCheck.too_slow, HealthCheck.filter_too_much]
# Shrinking a batch of 20 points takes minutes; the failure message names the point instead.
NO_SHRINK = [Phase.explicit, Phase.reuse, Phase.generate]


@pytest.fixture(scope="module", params=BACKENDS)
def backend(request):
    return quadgen.load(request.param)


def check_batch(model, X, U, P, S, label):
    f, A, B = model.f(X, U, P), model.A(X, U, P), model.B(X, U, P)
    mixed = model.inputs_from_rotor_speeds(S, P)
    squares = model.rotor_speed_squares_from_inputs(U, P)
    hover = model.hover_input(P)
    # A step that moves the state by at most ~10 %: beyond that, the rounding of the RK4 stages
    # (angles of thousands of radians at the extreme rates drawn) dominates any implementation.
    dt = min(0.01, 0.1 / (1 + np.abs(f).max()))
    x1 = model.step(X, U, dt, P)
    flushes = model.backend in FLUSHES_SUBNORMALS
    airframe = model.model_name

    def check(actual, name, *point, what):
        flush = flushing(name, *point, airframe=airframe) if flushes else 0.0
        assert_close(actual, *evaluate(name, *point, airframe=airframe), f"{label} {what} at point {i}", flush)

    for i in range(len(X)):
        x, u, p, s = X[i], U[i], P[i], S[i]
        check(f[i], "f", x, u, p, what="f")
        check(A[i], "A", x, u, p, what="A")
        check(B[i], "B", x, u, p, what="B")
        check(mixed[i], "inputs_from_rotor_speeds", s, p, what="mixer")
        check(squares[i], "rotor_speed_squares_from_inputs", u, p, what="W⁻¹u")
        check(hover[i], "hover_input", p, what="hover input")
        assert_close(x1[i], *step(x, u, dt, p), f"{label} step (dt = {dt:.3g}) at point {i}",
                     step_flushing(x, u, dt, p) if flushes else 0.0)
    return f, A, B, x1, dt


@settings(deadline=None, suppress_health_check=BATCHES, phases=NO_SHRINK)  # max_examples: the profile's
@given(points(COUNT))
def test_targets_agree_with_the_derivation(backend, batch):
    X, U, P, S = batch
    f, A, B, x1, dt = check_batch(backend, X, U, P, S, backend.backend)
    # Batched equals point by point.
    for i in (0, COUNT // 2, COUNT - 1):
        np.testing.assert_allclose(backend.f(X[i], U[i], P[i]), f[i], rtol=1e-15, atol=0)
        np.testing.assert_allclose(backend.A(X[i], U[i], P[i]), A[i], rtol=1e-15, atol=0)
        np.testing.assert_allclose(backend.step(X[i], U[i], dt, P[i]), x1[i], rtol=1e-15, atol=0)


@settings(max_examples=15, deadline=None, suppress_health_check=BATCHES, phases=NO_SHRINK)
@given(points(COUNT, near_gimbal=True))
def test_targets_agree_near_gimbal_lock(backend, batch):
    # 1/cos θ2 grows without bound; the bound on the terms grows with it, and every target must
    # still be as accurate as float64 allows relative to that.
    X, U, P, S = batch
    check_batch(backend, X, U, P, S, f"{backend.backend} near gimbal lock")


def test_one_parameter_set_broadcasts_over_a_batch(backend):
    rng = np.random.default_rng(3)
    X, U = rng.normal(size=(7, 12)), rng.normal(size=(7, 4))
    p = quadgen.Params.preset("hummingbird")
    together = backend.f(X, U, p)
    one_by_one = np.stack([backend.f(x, u, p) for x, u in zip(X, U)])
    np.testing.assert_allclose(together, one_by_one, rtol=1e-15, atol=0)
    np.testing.assert_allclose(backend.f(X, U, np.tile(p.array, (7, 1))), together, rtol=1e-15, atol=0)
    np.testing.assert_allclose(backend.A(X[0], U, p), np.stack([backend.A(X[0], u, p) for u in U]), rtol=1e-15, atol=0)


def test_rollout_is_repeated_steps(backend):
    rng = np.random.default_rng(4)
    p = quadgen.Params.preset("hummingbird")
    X0 = rng.normal(scale=0.3, size=(3, 12))
    U = backend.hover_input(p) + rng.normal(scale=1e-3, size=(3, 25, 4))
    X = backend.rollout(X0, U, 0.002, p)
    assert X.shape == (3, 26, 12)
    for n in range(3):
        x = X0[n]
        np.testing.assert_array_equal(X[n, 0], x)
        for t in range(25):
            x = backend.step(x, U[n, t], 0.002, p)
            np.testing.assert_allclose(X[n, t + 1], x, rtol=1e-13, atol=1e-13)
    single = backend.rollout(X0[1], U[1], 0.002, p)
    np.testing.assert_allclose(single, X[1], rtol=1e-15, atol=0)
    shared = backend.rollout(X0, U[0], 0.002, p)
    np.testing.assert_allclose(shared[2], backend.rollout(X0[2], U[0], 0.002, p), rtol=1e-15, atol=0)


def test_backends_agree_with_each_other_to_the_last_bits():
    rng = np.random.default_rng(5)
    X, U = rng.normal(size=(50, 12)), rng.normal(size=(50, 4))
    model, p = quadgen.vehicle("crazyflie")
    results = [quadgen.load(b, airframe=model.model_name) for b in BACKENDS]
    for name in ("f", "A", "B"):
        values = [getattr(m, name)(X, U, p) for m in results]
        for other in values[1:]:
            np.testing.assert_allclose(other, values[0], rtol=1e-13, atol=1e-13 * np.abs(values[0]).max())


@pytest.fixture(scope="module", params=[(b, a) for a in ("x", "hexa") for b in BACKENDS], ids=lambda pair: "-".join(pair))
def other_airframe(request):
    backend, airframe = request.param
    return quadgen.load(backend, airframe=airframe)


@settings(max_examples=10, deadline=None, suppress_health_check=BATCHES, phases=NO_SHRINK)
@given(st.data())
def test_every_airframes_model_agrees_with_its_own_derivation(other_airframe, data):
    """The x and hexa models as the plus model is tested above (fewer examples: f, A, B and the
    step are the same expressions in u for every airframe; the mixer and its inverse are each
    airframe's own)."""
    X, U, P, S = data.draw(points(COUNT, rotors=other_airframe.rotor_count))
    check_batch(other_airframe, X, U, P, S, f"{other_airframe.backend} {other_airframe.model_name}")


def test_the_dynamics_in_u_are_the_same_for_every_quadrotor_airframe():
    """f(x, u, p) is the airframe's only through W: in terms of u, plus, x (and hexa) agree bit for bit."""
    rng = np.random.default_rng(8)
    X, U, P = rng.normal(size=(40, 12)), rng.normal(size=(40, 4)), np.abs(rng.normal(size=(40, 8))) + 0.1
    plus = quadgen.load(airframe="plus")
    for airframe in ("x", "hexa"):
        other = quadgen.load(airframe=airframe)
        for name in ("f", "A", "B", "hover_input"):
            args = (P,) if name == "hover_input" else (X, U, P)
            np.testing.assert_array_equal(getattr(other, name)(*args), getattr(plus, name)(*args))


def test_the_target_table_drives_the_cli_the_runtime_and_the_tests():
    from quadgen import backends, cli, codegen

    assert cli.TARGETS == tuple(t.name for t in codegen.TABLE)  # report last, as the CLI renders it
    assert set(RUNTIME_BACKENDS) == set(backends.BACKENDS)
    for target in codegen.TABLE:
        if target.module is not None:
            assert callable(import_module(f"quadgen.codegen.{target.module}").files), target.name
        assert target.about and "\n" not in target.about
