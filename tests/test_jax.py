"""The JAX target as JAX users compose it: jit, vmap, jacfwd, grad through a lax.scan rollout, in
float64 and float32. The checked backend `load("jax")` is in every cross-backend test besides.

Float64 tests run under `jax.enable_x64(True)` (per thread, as a user's `jax_enable_x64` would);
float32 ones pass float32 arrays. References are independent: the derivation in 40-digit
arithmetic (tests/reference.py), central differences, the compiled extension.
"""

import functools
import math

import numpy as np
import pytest

import quadgen
from reference import assert_close, evaluate, flushing, step

jax = pytest.importorskip("jax")
jnp = jax.numpy

FUNCTIONS = quadgen.load("jax").functions
f, A, B = FUNCTIONS["f"], FUNCTIONS["A"], FUNCTIONS["B"]
# XLA's own code for every function (the generated module as it is, no kernel; what runs on a GPU).
XLA = quadgen.backends.generated("jax", "plus")
XLA_FUNCTIONS = {name: getattr(XLA, name) for name in FUNCTIONS}
CRAZYFLIE, HUMMINGBIRD = quadgen.Params.preset("crazyflie"), quadgen.Params.preset("hummingbird")
EPS32 = 2.0**-24  # float32's unit roundoff


@pytest.fixture
def x64():
    with jax.enable_x64(True):
        yield


def flights(rng, n, params):
    """n states anywhere away from gimbal lock (|cos θ2| ≥ 0.07) with inputs near hover."""
    X = np.concatenate([rng.uniform(-100, 100, (n, 3)), rng.uniform(-10, 10, (n, 3)),
                        rng.uniform(-math.pi, math.pi, (n, 3)), rng.uniform(-10, 10, (n, 3))], axis=1)
    X[:, 7] = rng.uniform(-1.5, 1.5, n)
    U = np.zeros((n, 4))
    U[:, :3] = rng.normal(scale=0.1 * params.l * params.m * params.g, size=(n, 3))
    U[:, 3] = params.m * params.g * rng.uniform(0.5, 1.5, n)
    return X, U


@pytest.fixture(params=["kernels", "xla"])
def functions(request):
    """load("jax").functions (the extension's kernels on CPU in float64), and XLA's code alone."""
    return FUNCTIONS if request.param == "kernels" else XLA_FUNCTIONS


def test_jacfwd_of_f_is_the_generated_A_and_B(x64, functions):
    rng = np.random.default_rng(21)
    f, A, B = functions["f"], functions["A"], functions["B"]
    for params in (CRAZYFLIE, HUMMINGBIRD):
        X, U = flights(rng, 25, params)
        p = params.array
        # One point at a time under vmap: jacfwd needs no batch axis of its own.
        dx, du = jax.jit(jax.vmap(jax.jacfwd(f, argnums=(0, 1)), in_axes=(0, 0, None)))(X, U, p)
        generated_A, generated_B = np.asarray(A(X, U, p)), np.asarray(B(X, U, p))
        for i in range(len(X)):
            for name, derivative, generated in (("A", dx, generated_A), ("B", du, generated_B)):
                exact, size = evaluate(name, X[i], U[i], p)
                # Both sides to 1e-12 of the size of the terms: the derivation's own tolerance.
                assert_close(derivative[i], exact, size, f"jacfwd of f, {name} at point {i}", flushing(name, X[i], U[i], p))
                assert_close(generated[i], exact, size, f"generated {name} at point {i}", flushing(name, X[i], U[i], p))


def tracking_loss(x0, U, p, dt=0.01, rollout=FUNCTIONS["rollout"]):
    """Squared distance from 1 m above the start over a 100-step rollout, plus the rates."""
    X = rollout(x0, U, dt, p)
    target = jnp.array([0.0, 0.0, -1.0])
    return jnp.sum((X[..., :3] - target) ** 2) + 0.1 * jnp.sum(X[..., 9:] ** 2)


def central_differences(loss, args, index, scale):
    """∂loss/∂args[index], entry by entry, by central differences of step 1e-5 × scale: every
    perturbed copy evaluated at once, under vmap."""
    base = np.asarray(args[index], dtype=float)
    steps = 1e-5 * np.broadcast_to(scale, base.shape).ravel()
    shifts = (np.eye(base.size) * steps[:, None]).reshape(-1, *base.shape)

    def at(value):
        return loss(*(value if i == index else a for i, a in enumerate(args)))

    batched = jax.jit(jax.vmap(at))
    differences = np.asarray(batched(base + shifts)) - np.asarray(batched(base - shifts))
    return (differences / (2 * steps)).reshape(base.shape)


@pytest.mark.slow
def test_the_gradient_through_a_100_step_rollout_is_central_differences(x64, functions):
    params = HUMMINGBIRD
    t = np.arange(100) * 0.01
    hover = params.m * params.g
    # A manoeuvre: rolling and pitching torques and a thrust that climbs, all of it nonlinear.
    U = np.stack([2e-3 * np.sin(3 * t), 1.5e-3 * np.cos(2 * t), 2e-4 * np.sin(t), hover * (1.05 + 0.05 * np.sin(4 * t))], -1)
    x0 = np.array([0.1, -0.2, 0.0, 0.3, 0.0, -0.1, 0.2, -0.1, 0.15, 0.5, -0.3, 0.2])
    args = (x0, U, params.array)
    loss = functools.partial(tracking_loss, rollout=functions["rollout"])
    gradients = jax.jit(jax.grad(loss, argnums=(0, 1, 2)))(*args)
    scales = (np.ones(12), np.array([1e-3, 1e-3, 1e-3, hover]), np.abs(params.array))
    for index, (name, scale) in enumerate(zip(("x0", "U", "p"), scales)):
        automatic = np.asarray(gradients[index])
        numeric = central_differences(loss, args, index, scale)
        largest = np.abs(automatic).max()
        assert largest > 0, name
        # Relative to the gradient's largest entry (entries near 0 have no relative accuracy).
        np.testing.assert_allclose(automatic, numeric, rtol=0, atol=1e-6 * largest, err_msg=f"d loss / d {name}")


def test_jit_and_vmap_agree_with_the_broadcast_functions_and_the_extension(x64, functions):
    rng = np.random.default_rng(22)
    X, U = flights(rng, 64, CRAZYFLIE)
    P = CRAZYFLIE.array * rng.uniform(0.9, 1.1, (64, 8))
    extension = quadgen.load()
    for name in ("f", "A", "B"):
        raw, compiled = functions[name], jax.jit(functions[name])
        broadcast = np.asarray(compiled(X, U, P))
        # Compiled, the same bits mapped or broadcast (XLA fuses a*b + c into one FMA, which
        # running op by op does not: eager results may differ in the last bit).
        np.testing.assert_array_equal(np.asarray(jax.jit(jax.vmap(raw))(X, U, P)), broadcast)
        np.testing.assert_allclose(np.asarray(raw(X, U, P)), broadcast, rtol=1e-14, atol=1e-14 * np.abs(broadcast).max())
        np.testing.assert_allclose(broadcast, getattr(extension, name)(X, U, P), rtol=1e-13,
                                   atol=1e-13 * np.abs(broadcast).max())
        # One parameter set for every state, and one state for every parameter set.
        np.testing.assert_array_equal(np.asarray(jax.jit(jax.vmap(raw, in_axes=(0, 0, None)))(X, U, P[0])),
                                      np.asarray(compiled(X, U, P[0])))
        np.testing.assert_array_equal(np.asarray(jax.jit(jax.vmap(raw, in_axes=(None, None, 0)))(X[0], U[0], P)),
                                      np.asarray(compiled(X[0], U[0], P)))


def test_the_scan_rollout_is_repeated_steps_and_vmaps_over_vehicles(x64, functions):
    rng = np.random.default_rng(23)
    x0 = rng.normal(scale=0.2, size=(5, 12))
    U = CRAZYFLIE.m * CRAZYFLIE.g * np.array([0, 0, 0, 1.0]) + rng.normal(scale=1e-4, size=(5, 30, 4))
    p, dt = CRAZYFLIE.array, 0.002
    X = np.asarray(jax.jit(functions["rollout"])(x0, U, dt, p))
    assert X.shape == (5, 31, 12)
    x = x0
    for k in range(30):
        x = functions["step"](x, U[:, k], dt, p)
        np.testing.assert_allclose(X[:, k + 1], np.asarray(x), rtol=1e-14, atol=1e-14)
    mapped = jax.jit(jax.vmap(functions["rollout"], in_axes=(0, 0, None, None)))(x0, U, dt, p)
    np.testing.assert_array_equal(np.asarray(mapped), X)
    # The checked backend runs the kernels: the same bits as theirs, XLA's to rounding.
    np.testing.assert_allclose(quadgen.load("jax", airframe="x").rollout(x0, U, dt, CRAZYFLIE), X,
                               rtol=0 if functions is FUNCTIONS else 1e-14, atol=0 if functions is FUNCTIONS else 1e-14)


def test_angles_beyond_the_reduction_take_xlas_sine_and_cosine(x64, functions):
    """A batch with an angle the reduction does not keep exact (|θ| > 1e6 rad, or 8192 in float32)
    takes XLA's sin and cos for every point, to the same tolerances (the kernels: libm's for that
    lane); NaN propagates."""
    f = functions["f"]
    rng = np.random.default_rng(25)
    X, U = flights(rng, 8, CRAZYFLIE)
    X[3, 6] = 3.0e7 + 0.25  # one vehicle's yaw, many turns round
    p = CRAZYFLIE.array
    values = np.asarray(jax.jit(f)(X, U, p))
    for i in range(len(X)):
        exact, size = evaluate("f", X[i], U[i], p)
        assert_close(values[i], exact, size, f"f at point {i}", flushing("f", X[i], U[i], p))
    low = float32(X, U, p)
    low[0][3, 6] = 1.0e4
    high = np.asarray(jax.jit(f)(*(a.astype(float) for a in low)))  # float64 at the same inputs
    np.testing.assert_allclose(np.asarray(jax.jit(f)(*low)), high, rtol=0, atol=1e-6 * np.abs(high).max())
    X[5, 8] = np.nan
    values = np.asarray(jax.jit(f)(X, U, p))
    assert np.isnan(values[5]).any() and np.isfinite(np.delete(values, 5, axis=0)).all()


def test_the_raw_functions_check_nothing_and_the_backend_checks_outside(x64):
    x = np.zeros(12)
    x[7], x[11] = math.pi / 2, 1.0  # at gimbal lock (cos θ2 = 6e-17), yawing
    u = np.asarray(FUNCTIONS["hover_input"](CRAZYFLIE.array))
    assert np.abs(np.asarray(jax.jit(f)(x, u, CRAZYFLIE.array))).max() > 1e15  # evaluated: 1/cos θ2
    with pytest.raises(quadgen.SingularStateError):
        quadgen.load("jax", airframe="x").f(x, u, CRAZYFLIE)
    bad = CRAZYFLIE.array.copy()
    bad[0] = -1.0
    assert np.isfinite(np.asarray(f(np.zeros(12), u, bad))).all()
    assert np.isnan(np.asarray(FUNCTIONS["rotor_speeds_from_inputs"](jnp.array([0, 0, 0.01, 0.0]), CRAZYFLIE.array))).any()


def test_the_backend_is_float64_whatever_the_callers_x64():
    assert not jax.config.x64_enabled  # JAX's default in this process
    x = np.linspace(0.1, 1.2, 12)
    u = np.array([1e-5, -2e-5, 3e-6, 0.3])
    value = quadgen.load("jax", airframe="x").f(x, u, CRAZYFLIE)
    assert value.dtype == np.float64 and value.flags.writeable
    np.testing.assert_allclose(value, quadgen.load(airframe="x").f(x, u, CRAZYFLIE), rtol=1e-14, atol=1e-14)
    assert f(x, u, CRAZYFLIE.array).dtype == jnp.float32  # the raw functions follow JAX's setting


def float32(*arrays):
    return [np.asarray(a, dtype=np.float32) for a in arrays]


@pytest.mark.parametrize("params", [CRAZYFLIE, HUMMINGBIRD], ids=["crazyflie", "hummingbird"])
def test_float32_error_bound(x64, params):
    """The bound documented in docs/targets.md. At the same inputs (float32 values), f, A and B
    in float32 are within 4 float32 roundoffs of the size of the terms (2.4 measured), and a step
    within one of its own rounding bound (0.5 measured); from float64 inputs, their rounding to
    float32 adds up to 1.6e-6 of a result's largest entry (measured on these flights); a 100-step
    rollout of 2 ms steps stays within 1e-7 m of float64's (3e-8 measured)."""
    rng = np.random.default_rng(24)
    X, U = flights(rng, 40, params)
    X, U, p = (np.asarray(a, dtype=np.float32).astype(float) for a in (X, U, params.array))  # representable
    for name in ("f", "A", "B"):
        low = np.asarray(jax.jit(FUNCTIONS[name])(*float32(X, U, p)))
        assert low.dtype == np.float32
        for i in range(len(X)):
            exact, size = evaluate(name, X[i], U[i], p)
            excess = np.abs(low[i] - exact) - 4 * EPS32 * (np.abs(exact) + size)
            assert (excess <= 0).all(), f"float32 {name} at point {i}: {excess.max():.3g} beyond the bound"
    dt = 0.002
    low = np.asarray(jax.jit(FUNCTIONS["step"])(*float32(X, U), dt, *float32(p)))
    for i in range(len(X)):
        exact, size = step(X[i], U[i], dt, p)
        assert (np.abs(low[i] - exact) <= EPS32 * (np.abs(exact) + size)).all(), f"float32 step at point {i}"
    # From float64 inputs, rounded on the way in.
    X64, U64 = flights(rng, 200, params)
    for name, bound in (("f", 1e-6), ("A", 2e-6), ("B", 2e-7)):
        high = np.asarray(jax.jit(FUNCTIONS[name])(X64, U64, params.array)).reshape(200, -1)
        low = np.asarray(jax.jit(FUNCTIONS[name])(*float32(X64, U64, params.array))).reshape(200, -1)
        assert (np.abs(low - high).max(axis=1) <= bound * np.abs(high).max(axis=1)).all(), name
    x0 = np.zeros((50, 12))
    x0[:, 6:9], x0[:, 9:] = rng.uniform(-0.3, 0.3, (50, 3)), rng.uniform(-1, 1, (50, 3))
    schedule = np.tile([0, 0, 0, params.m * params.g], (50, 100, 1)) + rng.normal(scale=1e-5, size=(50, 100, 4))
    high = np.asarray(jax.jit(FUNCTIONS["rollout"])(x0, schedule, dt, params.array))
    low = np.asarray(jax.jit(FUNCTIONS["rollout"])(*float32(x0, schedule), dt, *float32(params.array)))
    assert np.abs(low[:, :, :3] - high[:, :, :3]).max() <= 1e-7


def test_float32_without_x64_is_jaxs_default():
    assert not jax.config.x64_enabled
    x, u = np.linspace(0.1, 1.2, 12), np.array([1e-5, -2e-5, 3e-6, 0.3])
    # float64 arrays are taken as float32, as everywhere in JAX without x64.
    value = jax.jit(f)(x, u, CRAZYFLIE.array)
    assert value.dtype == jnp.float32
    np.testing.assert_array_equal(np.asarray(value), np.asarray(jax.jit(f)(*float32(x, u, CRAZYFLIE.array))))


def lqr_flight(params, vehicles):
    """An LQR design about hover, and starts that yaw the long way round (past π) and saturate
    rotors early on: x0 (vehicles, 12)."""
    from quadgen import control

    design = control.lqr(quadgen.load(), params)
    x0 = np.zeros((vehicles, 12))
    x0[:, 0], x0[:, 2], x0[:, 6] = np.linspace(0.5, 1.5, vehicles), -0.5, np.linspace(2.0, 4.0, vehicles)
    return design, x0


def test_the_closed_loop_is_the_extensions(x64):
    """One lax.scan against the extension's closed loop in C: every state, applied input and
    saturation flag of 300 steps, to 1e-12 of the size each entry takes over the flight."""
    params, dt, steps = HUMMINGBIRD, 0.004, 300
    design, x0 = lqr_flight(params, 4)
    bias = np.array([0.0, 1e-3, 0.0, 0.05])
    limits = (params.sigma_min, params.sigma_max)
    flight = quadgen.load().closed_loop(x0, design, dt, params, steps, bias=bias)
    reference = np.broadcast_to(design.x_ref, (steps, 12))
    X, U, S = (np.asarray(a) for a in jax.jit(FUNCTIONS["closed_loop"])(x0, design.K, reference, design.u_ref, dt,
                                                                        params.array, limits, bias))
    assert S.any() and not S.all()  # rotors saturate, then fly free
    np.testing.assert_array_equal(S, flight.saturated)
    for name, ours, theirs in (("x", X, flight.x), ("u", U, flight.u)):
        size = np.abs(theirs).max(axis=-2, keepdims=True)
        assert (np.abs(ours - theirs) <= 1e-12 * size).all(), name
    # The backend's closed loop is this scan, stopped at gimbal lock as every backend's.
    through = quadgen.load("jax").closed_loop(x0, design, dt, params, steps, bias=bias)
    np.testing.assert_array_equal(through.x, X)
    np.testing.assert_array_equal(through.stopped, [-1] * 4)


def test_the_gradient_of_a_closed_loop_flight_with_respect_to_K_is_central_differences(x64):
    """A cost of the flight (position and yaw errors, effort) differentiated through 200 steps of
    the closed loop, with respect to every gain: within 1e-6 of the gradient's largest entry."""
    params, dt, steps = HUMMINGBIRD, 0.004, 200
    design, x0 = lqr_flight(params, 1)
    x0 = x0[0] * 0.3  # no rotor at a limit: the cost is smooth in K
    reference = np.broadcast_to(design.x_ref, (steps, 12))

    def cost(K):
        X, U, saturated = FUNCTIONS["closed_loop"](x0, K, reference, design.u_ref, dt, params.array)
        return jnp.sum(X[:, :3] ** 2) + jnp.sum(X[:, 6] ** 2) + 10.0 * jnp.sum((U - design.u_ref) ** 2)

    assert not np.asarray(FUNCTIONS["closed_loop"](x0, design.K, reference, design.u_ref, dt, params.array)[2]).any()
    automatic = np.asarray(jax.jit(jax.grad(cost))(design.K))
    numeric = central_differences(cost, (design.K,), 0, np.abs(design.K) + 1e-3)
    largest = np.abs(automatic).max()
    assert largest > 0
    np.testing.assert_allclose(automatic, numeric, rtol=0, atol=1e-6 * largest)
