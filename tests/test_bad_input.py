"""Bad input at run time: the same documented behaviour in every backend (see docs/bad-input.md)."""

import math

import numpy as np
import pytest

import quadgen
from quadgen import ParamsError, SingularStateError
from quadgen.codegen import RUNTIME_BACKENDS

BACKENDS = RUNTIME_BACKENDS  # every target that has a runtime backend
P = quadgen.Params.preset("crazyflie")
HOVER = np.array([0.0, 0.0, 0.0, P.m * P.g])


@pytest.fixture(scope="module")
def everyone():
    return [quadgen.load(b, airframe=P.airframe) for b in BACKENDS]


def messages(everyone, call, error):
    """Call on every backend, expecting `error`; return the messages (one per backend)."""
    texts = []
    for model in everyone:
        with pytest.raises(error) as caught:
            call(model)
        texts.append(str(caught.value))
    return texts


@pytest.mark.parametrize("index, name, value, bound", [
    (0, "m", -1.0, "> 0"), (1, "g", -9.8, ">= 0"), (5, "J1", 0.0, "> 0"), (3, "k_f", math.nan, "> 0"),
    (4, "k_m", math.inf, "> 0"),
])
def test_raw_parameter_arrays_are_validated_naming_the_field(everyone, index, name, value, bound):
    bad = P.array.copy()
    bad[index] = value
    texts = messages(everyone, lambda m: m.f(np.zeros(12), HOVER, bad), ParamsError)
    assert len(set(texts)) == 1 and texts[0].startswith(f"p: {name} must be {bound} (")
    batch = np.tile(P.array, (4, 1))
    batch[2, index] = value
    texts = messages(everyone, lambda m: m.step(np.zeros((4, 12)), HOVER, 0.01, batch), ParamsError)
    assert len(set(texts)) == 1 and texts[0].endswith("(point 2)")


def test_zero_gravity_is_a_valid_parameter(everyone):
    free = P.replace(g=0.0)
    for model in everyone:
        np.testing.assert_array_equal(model.f(np.zeros(12), np.zeros(4), free), np.zeros(12))


def test_nan_and_inf_in_x_and_u_propagate_the_same_everywhere(everyone):
    # Documented choice: non-finite states and inputs are not rejected; they propagate to the
    # entries they reach, identically in every backend.
    x = np.linspace(0.1, 1.2, 12)
    x[6] = np.nan  # yaw: reaches v̇1, v̇2 only
    u = HOVER.copy()
    u[0] = np.inf  # torque about x: reaches ẇ1 only
    masks = [np.isnan(m.f(x, u, P)) | np.isinf(m.f(x, u, P)) for m in everyone]
    assert all((mask == masks[0]).all() for mask in masks)
    assert list(np.flatnonzero(masks[0])) == [3, 4, 9]


def test_gimbal_lock_refused_by_f_a_b_and_step_with_the_same_message(everyone):
    x = np.zeros(12)
    x[7] = math.pi / 2  # cos θ2 = 6.1e-17
    for call in (lambda m: m.f(x, HOVER, P), lambda m: m.A(x, HOVER, P), lambda m: m.B(x, HOVER, P),
                 lambda m: m.step(x, HOVER, 0.01, P)):
        texts = messages(everyone, call, SingularStateError)
        assert len(set(texts)) == 1, texts
        assert "|cos_theta2| = 6.12323e-17 is below min_regularity = 1e-06" in texts[0] and "gimbal lock" in texts[0]
    batch = np.zeros((3, 12))
    batch[1, 7] = -math.pi / 2
    texts = messages(everyone, lambda m: m.f(batch, HOVER, P), SingularStateError)
    assert len(set(texts)) == 1 and texts[0].startswith("f: point 1: |cos_theta2|")


def test_the_guard_is_a_threshold_of_the_loaded_model():
    x = np.zeros(12)
    x[7] = math.pi / 2 - 1e-4  # |cos θ2| = 1e-4
    assert np.isfinite(quadgen.load(airframe=P.airframe).f(x, HOVER, P)).all()
    with pytest.raises(SingularStateError):
        quadgen.load(airframe=P.airframe, min_regularity=1e-3).f(x, HOVER, P)
    x[7] = math.pi / 2
    assert quadgen.load(airframe=P.airframe, min_regularity=0).f(x, HOVER, P)[6] == 0  # off: evaluates (w = 0 here)
    with pytest.raises(ValueError, match="min_regularity: must be >= 0"):
        quadgen.load(airframe=P.airframe, min_regularity=-1)


def test_rollout_stops_at_the_step_that_crosses_gimbal_lock(everyone):
    # Pitching up at 2 rad/s from level crosses θ2 = π/2 between 0.78 s and 0.79 s.
    x0 = np.zeros(12)
    x0[10] = 2.0
    steps, dt = 100, 0.01
    U = np.tile(np.zeros(4), (steps, 1))
    errors = []
    for model in everyone:
        with pytest.raises(SingularStateError) as caught:
            model.rollout(np.stack([np.zeros(12), x0]), U, dt, P.replace(g=0.0))
        errors.append(caught.value)
    assert len({str(e) for e in errors}) == 1, [str(e) for e in errors]
    error = errors[0]
    assert (error.point, error.step) == (1, 79)
    assert str(error).startswith("rollout: point 1: cos_theta2 changed sign from 0.0107961 to -0.00920354 at step 79,")
    assert "crossing the singularity (cos θ2" in str(error)
    k = error.step
    for e in errors:
        X = e.states
        assert X.shape == (2, steps + 1, 12)
        assert np.isfinite(X[0]).all()  # the other vehicle flew on
        assert np.isfinite(X[1, : k + 1]).all() and np.isnan(X[1, k + 1:]).all()
        assert math.cos(X[1, k, 7]) < 0 < math.cos(X[1, k - 1, 7])
        np.testing.assert_allclose(X, errors[0].states, rtol=1e-12, equal_nan=True)


def test_rollout_from_a_locked_state_stops_at_step_0(everyone):
    x0 = np.zeros(12)
    x0[7] = math.pi / 2 - 3e-7
    texts = messages(everyone, lambda m: m.rollout(x0, np.zeros((5, 4)), 0.01, P), SingularStateError)
    assert len(set(texts)) == 1
    assert texts[0].startswith("rollout: |cos_theta2| = 3e-07 is below min_regularity = 1e-06 at step 0 (")


def test_memory_errors_name_the_argument_or_the_result(everyone):
    huge = np.broadcast_to(np.zeros(4), (2**40, 4))  # a view of 32 TiB; converting it needs memory
    for model in everyone:
        with pytest.raises(MemoryError, match="U: cannot be converted to float64 values"):
            model.rollout(np.zeros(12), huge, 0.01, P)
    for model in (m for m in everyone if m.backend != "casadi"):  # CasADi would build the 2**24-step function first
        with pytest.raises(MemoryError, match="rollout: not enough memory for a result"):
            model.rollout(np.zeros((2**20, 12)), np.zeros((2**24, 4)), 0.01, P)


class FloatRaises:
    """A number whose own conversion fails: its error is the caller's to see, as float() shows it."""

    def __float__(self):
        raise RuntimeError("no float today")


ROUNDED = "cannot be converted to a float64 without rounding: 9007199254740993 would become 9007199254740992.0"


@pytest.mark.parametrize("dt, error, message", [
    (10**400, OverflowError, "dt: too large for a float64, got int"),
    (2**53 + 1, ValueError, f"dt: {ROUNDED}"),
    (np.int64(2**53 + 1), ValueError, f"dt: {ROUNDED}"),
    (FloatRaises(), RuntimeError, "no float today"),
    (b"0.1", TypeError, "dt: expected a real number, got bytes"),
], ids=["10**400", "2**53+1", "int64 2**53+1", "__float__ raises", "bytes"])
def test_dt_is_taken_alike_everywhere(everyone, dt, error, message):
    texts = messages(everyone, lambda m: m.step(np.zeros(12), HOVER, dt, P), error)
    assert texts == [message] * len(everyone)


@pytest.mark.parametrize("dt", [2**53, np.int64(2**60), np.array(1e20), np.float32(0.01)])
def test_numbers_float64_holds_exactly_are_taken_as_dt(everyone, dt):
    x = np.linspace(0.1, 1.2, 12)
    for model in everyone:
        np.testing.assert_array_equal(model.step(x, HOVER, dt, P), model.step(x, HOVER, float(dt), P))


@pytest.mark.parametrize("limit, error, message", [
    (10**400, OverflowError, "min_regularity: too large for a float64, got int"),
    ("0.5", TypeError, "min_regularity: expected a real number, got str"),
    (FloatRaises(), RuntimeError, "no float today"),
    (-1, ValueError, "min_regularity: must be >= 0, got -1"),
])
def test_min_regularity_is_taken_alike_everywhere(limit, error, message):
    texts = []
    for backend in (quadgen.backends.BACKENDS[b]() for b in BACKENDS):
        with pytest.raises(error) as caught:
            backend["f"](np.zeros(12), HOVER, P.array, limit)
        texts.append(str(caught.value))
    assert texts == [message] * len(BACKENDS)


def test_integer_arrays_float64_would_round_are_refused_naming_the_value(everyone):
    x = np.zeros((3, 12), dtype=np.int64)
    x[1, 2] = 2**53 + 1  # q3 of point 1: the first that float64 rounds, in C order
    x[2, 0] = 2**62 + 1
    texts = messages(everyone, lambda m: m.f(x, HOVER, P), ValueError)
    assert texts == ["x: cannot be converted to float64 values without rounding: 9007199254740993 would become "
                     "9007199254740992.0"] * len(everyone)
    texts = messages(everyone, lambda m: m.f(np.zeros(12), np.full(4, 2**64 - 1, dtype=np.uint64), P), ValueError)
    assert texts == ["u: cannot be converted to float64 values without rounding: 18446744073709551615 would become "
                     "1.8446744073709552e+19"] * len(everyone)
    schedule = [[0, 0, 0, 2**53 + 1]] * 3  # a list of Python ints: NumPy makes it int64
    texts = messages(everyone, lambda m: m.rollout(np.zeros(12), schedule, 0.01, P), ValueError)
    assert texts == ["U: cannot be converted to float64 values without rounding: 9007199254740993 would become "
                     "9007199254740992.0"] * len(everyone)


def test_integer_arrays_float64_holds_exactly_are_taken(everyone):
    x = np.zeros(12, dtype=np.int64)
    x[:3] = [2**60, -2**63, 2**53]  # beyond 2**53, but powers of two: exact
    exact = np.array([0, 0, 0, 2**63], dtype=np.uint64)
    for model in everyone:
        np.testing.assert_array_equal(model.f(x, HOVER, P), model.f(x.astype(float), HOVER, P))
        np.testing.assert_array_equal(model.f(np.zeros(12), exact, P), model.f(np.zeros(12), exact.astype(float), P))


@pytest.mark.parametrize("empty", ["x0", "U", "p"])
def test_a_rollout_of_zero_vehicles_is_empty_at_once_in_every_backend(everyone, empty):
    """(0, T + 1, 12) whichever argument has no vehicles: the NumPy backend used to step through
    all T steps, CasADi to build a T-step function (or fail to concatenate no schedules)."""
    steps = 5000
    x0 = np.zeros((0, 12)) if empty == "x0" else np.zeros(12)
    U = np.zeros((0, steps, 4)) if empty == "U" else np.tile(HOVER, (steps, 1))
    p = np.zeros((0, 8)) if empty == "p" else P
    for model in everyone:
        X = model.rollout(x0, U, 0.01, p)
        assert (X.shape, X.dtype) == ((0, steps + 1, 12), np.float64), model.backend
