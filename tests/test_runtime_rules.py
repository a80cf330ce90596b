"""The closed loop's per-vehicle rules in every backend, word for word the same, on the notes'
model (crazyflie: x) and on a variant's (crazyflie_full: x_full, a quaternion and first-order
rotors): flight_metrics' settle_band (a number > 0 for all vehicles, or one per vehicle, (N,),
which makes N vehicles as any per-vehicle argument does), the shape of one flight's metrics (0-d,
as f's result is one point's), and the most steps a flight takes (2**53)."""

import numpy as np
import pytest

import quadgen
from quadgen import control
from quadgen.codegen import RUNTIME_BACKENDS
from quadgen.control.metrics import NAMES

DT = 0.004
# Each vehicle's flight: from 0.5 m off, it settles into 0.1 m, not into 1 mm, within these steps.
STEPS = {"crazyflie": 250, "crazyflie_full": 500}


@pytest.fixture(scope="module", params=RUNTIME_BACKENDS)
def backend(request):
    return request.param


@pytest.fixture(scope="module", params=sorted(STEPS))
def vehicle(backend, request):
    """(model, p, design, the flight's steps, its start: hovering 0.5 m off along q1)."""
    model, p = quadgen.vehicle(request.param, backend)
    design = control.lqr(model, p)
    x0 = np.array(design.x_ref, dtype=float)
    x0[0] += 0.5  # q1, the first state of every model
    return model, p, design, STEPS[request.param], x0


def test_one_flight_has_0d_metrics_and_a_band_per_vehicle_makes_that_many(vehicle):
    model, p, design, STEPS, x0 = vehicle
    one = model.flight_metrics(x0, design, DT, p, STEPS, 0.1)
    for name in (*NAMES, "stopped"):
        assert np.shape(getattr(one, name)) == (), name
    # a list of one band is a batch of one vehicle, as x0 of shape (1, 12) is
    assert model.flight_metrics(x0, design, DT, p, STEPS, [0.1]).settling_time.shape == (1,)
    # two bands, everything else shared: the same flight twice, each measured against its band
    both = model.flight_metrics(x0, design, DT, p, STEPS, [0.1, 0.001])
    narrow = model.flight_metrics(x0, design, DT, p, STEPS, 0.001)
    assert both.settling_time.shape == (2,) and both.stopped.shape == (2,)
    assert both.settling_time[0] == one.settling_time and both.settling_time[1] == narrow.settling_time
    assert 0 < one.settling_time < narrow.settling_time  # later into the narrow band (or never: inf)
    # CasADi's loop of two vehicles is not bit for bit its loop of one (its paths differ by about
    # 1e-15 m, an ulp in the control law's sums); every other backend's are the same bits.
    same = (lambda a, b: np.isclose(a, b, rtol=1e-12, atol=1e-15)) if model.backend == "casadi" else np.equal
    for name in NAMES:
        assert same(getattr(both, name)[0], getattr(one, name)), name
    # the paths: what closed_loop flies, measured by hand against each band
    flight = model.closed_loop(x0, design, DT, p, STEPS)
    distance = np.linalg.norm(flight.x[:, :3] - design.x_ref[:3], axis=-1)
    assert both.max_position_error[1] == pytest.approx(distance.max(), rel=1e-12)
    outside = np.flatnonzero(distance > 0.1)
    assert one.settling_time == pytest.approx((outside[-1] + 1) * DT, rel=1e-12)


def test_bands_per_vehicle_with_vehicles_per_x0(vehicle):
    model, p, design, STEPS, _ = vehicle
    x0 = np.tile(design.x_ref, (3, 1))
    x0[:, 0] += [0.2, 0.5, 1.0]
    metrics = model.flight_metrics(x0, design, DT, p, STEPS, [0.05, 0.05, 0.2])
    for i in range(3):
        alone = model.flight_metrics(x0[i], design, DT, p, STEPS, [0.05, 0.05, 0.2][i])
        assert metrics.settling_time[i] == alone.settling_time
        assert metrics.max_position_error[i] == pytest.approx(float(alone.max_position_error), rel=1e-13)


@pytest.mark.parametrize("band, error, words", [
    (-1, ValueError, "settle_band: must be > 0 and finite (m), got -1.0"),
    (0.0, ValueError, "settle_band: must be > 0 and finite (m), got 0.0"),
    (np.nan, ValueError, "settle_band: must be > 0 and finite (m), got nan"),
    (np.inf, ValueError, "settle_band: must be > 0 and finite (m), got inf"),
    ([0.1, -0.5, 0.2], ValueError, "settle_band: must be > 0 and finite (m), got -0.5 for a vehicle"),
    ("0.1", TypeError, "settle_band: cannot be converted to float64 values: Cannot cast array data from "
                       "dtype('<U3') to dtype('float64') according to the rule 'safe'"),
    (None, TypeError, "settle_band: cannot be converted to float64 values: Cannot cast array data from "
                      "dtype('O') to dtype('float64') according to the rule 'safe'"),
    ([[0.1], [0.2]], ValueError, "settle_band: expected a number or one per vehicle, shape (N,), got shape (2, 1)"),
    ([0.1, [0.2]], ValueError, "settle_band: cannot be converted to float64 values: "),
    (np.array([2**53 + 1]), ValueError, "settle_band: cannot be converted to float64 values without rounding: "
                                        "9007199254740993 would become 9007199254740992.0"),
])
def test_a_bad_settle_band_is_refused_by_name(vehicle, band, error, words):
    model, p, design, STEPS, x0 = vehicle
    with pytest.raises(error) as caught:
        model.flight_metrics(x0, design, DT, p, STEPS, band)
    assert str(caught.value).startswith(words)


def test_settle_bands_for_other_vehicles_than_x0s_are_refused(vehicle):
    model, p, design, STEPS, x0 = vehicle
    with pytest.raises(ValueError, match=r"^x0 has 3 points but settle_band has 2$"):
        model.flight_metrics(np.tile(x0, (3, 1)), design, DT, p, STEPS, [0.1, 0.2])


@pytest.mark.parametrize("steps", [2**63, 2**53 + 1, 10**30, np.uint64(2**63)])
def test_too_many_steps_are_refused_by_name(vehicle, steps):
    model, p, design, _, x0 = vehicle
    words = (f"steps: too large, at most 2**53 (beyond it a float64 no longer counts a flight's steps exactly), "
             f"got {int(steps)}")
    with pytest.raises(ValueError) as caught:
        model.closed_loop(x0, design, DT, p, steps)
    assert str(caught.value) == words
    with pytest.raises(ValueError) as caught:
        model.flight_metrics(x0, design, DT, p, steps, 0.1)
    assert str(caught.value) == words


@pytest.mark.parametrize("preset", sorted(STEPS))
def test_the_extensions_own_functions_hold_the_same_rules(preset):
    """The C functions under closed_loop and flight_metrics (load().functions), called directly."""
    model, p = quadgen.vehicle(preset)
    design = control.lqr(model, p)
    x0 = np.array(design.x_ref, dtype=float)
    x0[0] += 0.5
    args = [x0, design.K.reshape(-1), design.x_ref, design.u_ref, np.zeros(len(design.u_ref)), (0.0, 3000.0), p.array,
            p.array, DT]
    metrics, _ = model.functions["flight_metrics"](*args, 5, [0.1])
    assert metrics.shape == (5,)
    for steps, words in ((2**63, "steps: too large, at most 2**53 (beyond it a float64 no longer counts a flight's "
                                 "steps exactly), got 9223372036854775808"),
                         (-2**70, f"steps: must be >= 0, got {-2**70}")):
        for name, tail in (("closed_loop", ()), ("flight_metrics", ([0.1],))):
            with pytest.raises(ValueError) as caught:
                model.functions[name](*args, steps, *tail)
            assert str(caught.value) == words
    with pytest.raises(ValueError) as caught:
        model.functions["flight_metrics"](*args, 5, [-1.0])
    assert str(caught.value) == "settle_band: must be > 0 and finite (m), got -1.0"
    with pytest.raises(ValueError) as caught:
        model.functions["flight_metrics"](np.tile(x0, (2, 1)), *args[1:], 5, [[0.1], [np.nan]])
    assert str(caught.value) == "settle_band: must be > 0 and finite (m), got nan for a vehicle"
