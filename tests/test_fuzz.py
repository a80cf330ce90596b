"""Fuzzing the extension: shapes, dtypes, strides and values, compared with the NumPy backend.

Whatever it is given, the extension returns a result or raises ValueError, TypeError or
MemoryError — never crashes — and does exactly what the NumPy backend does. `make asan-test`
runs this file against the extension built with AddressSanitizer, with more examples
(QUADGEN_FUZZ_EXAMPLES).
"""

import os
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import quadgen

EXAMPLES = int(os.environ.get("QUADGEN_FUZZ_EXAMPLES", "150"))
P = quadgen.Params.preset("crazyflie").array
WIDTHS = {"x": 12, "u": 4, "p": 8}
# Every model's extension is fuzzed: the rotor count sets the width of sigma.
ROTORS = {"plus": 4, "x": 4, "hexa": 6}
SIGNATURES = {
    "f": ("x", "u", "p"), "A": ("x", "u", "p"), "B": ("x", "u", "p"),
    "linearize": ("x", "u", "p"), "linearize_nonzeros": ("x", "u", "p"),
    "A_nonzeros": ("x", "u", "p"), "B_nonzeros": ("x", "u", "p"),
    "inputs_from_rotor_speeds": ("sigma", "p"), "rotor_speed_squares_from_inputs": ("u", "p"),
    "hover_input": ("p",), "regularity": ("x",), "rotation": ("x",),
}
DTYPES = [np.float64, np.float32, np.int64, np.int8, np.bool_, np.complex128, np.uint64]
VALUES = st.one_of(st.floats(-10, 10), st.sampled_from([0.0, np.nan, np.inf, -np.inf, 1e308, -1e-308, 5e-324]))


@st.composite
def arrays(draw, width, leading=1):
    """An argument: mostly the right width, sometimes not; any dtype, layout and values."""
    batch = draw(st.sampled_from([(), (0,), (1,), (3,), (7,)]))
    inner = (draw(st.sampled_from([1, 5])),) if leading == 2 else ()
    last = draw(st.sampled_from([width, width, width, width - 1, width + 1, 0]))
    shape = batch + inner + (last,)
    if draw(st.integers(0, 20)) == 0:
        shape = draw(st.sampled_from([(), (2, 2, 2, width), (width, 1)]))
    size = int(np.prod(shape)) if shape else 1
    values = np.array(draw(st.lists(VALUES, min_size=size, max_size=size)), dtype=np.float64).reshape(shape)
    dtype = draw(st.sampled_from(DTYPES))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        array = values.astype(dtype)
    layout = draw(st.sampled_from(["plain", "strided", "fortran", "readonly", "list", "broadcast", "reversed"]))
    if layout == "strided":
        array = np.repeat(array, 2, axis=-1)[..., ::2] if array.ndim else array
    elif layout == "fortran":
        array = np.asfortranarray(array)
    elif layout == "readonly":
        array = array.copy()
        array.flags.writeable = False
    elif layout == "list":
        array = array.tolist()
    elif layout == "broadcast" and array.ndim >= 1:
        array = np.broadcast_to(array[..., :1, :] if array.ndim >= 2 else array, array.shape)
    elif layout == "reversed" and array.ndim >= 1:
        array = array[..., ::-1]
    return array


def outcome(call):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return "result", call()
        except (ValueError, TypeError, MemoryError) as error:
            return type(error), str(error)


def tame(states):
    """Which trajectories (rows of a step, vehicles of a rollout) keep their angles and rates
    within 1e3: beyond, a fuzzed step (dt = -1, rates of 1e18) makes the states small differences
    of huge terms, or angles whose sines no two libraries round alike, and their values mean
    nothing. test_targets bounds a step's error by its terms on states that mean something."""
    return np.all(np.abs(states[..., 6:]) <= 1e3, axis=(-1, -2) if states.ndim == 3 else -1)


def same(a, b, dynamics=False):
    assert a[0] == b[0], (a, b)
    if a[0] != "result":
        assert a[1] == b[1], (a, b)
    else:
        results = zip(a[1], b[1]) if isinstance(a[1], tuple) else [(a[1], b[1])]
        assert isinstance(a[1], tuple) == isinstance(b[1], tuple)
        for got, want in results:
            assert got.shape == want.shape
            if dynamics:  # steps and rollouts: compared where they mean something, RK4's rounding allowed
                keep = tame(np.nan_to_num(want, nan=0.0))
                got, want = got[keep], want[keep]
            np.testing.assert_allclose(got, want, rtol=1e-9 if dynamics else 1e-12, atol=1e-300, equal_nan=True)


@st.composite
def calls(draw):
    airframe = draw(st.sampled_from(sorted(ROTORS)))
    widths = {**WIDTHS, "sigma": ROTORS[airframe]}
    name = draw(st.sampled_from([*SIGNATURES, "step", "rollout"]))
    if name == "step":
        groups, extra = ("x", "u", "p"), draw(st.sampled_from([0.01, 0, -1.0, np.nan, "0.1", None, 1e300]))
    elif name == "rollout":
        groups, extra = ("x", "U", "p"), draw(st.sampled_from([0.01, 0.0, np.inf]))
    else:
        groups, extra = SIGNATURES[name], None
    args = [draw(arrays(widths.get(g, 4), leading=2 if g == "U" else 1)) if g != "p" or draw(st.booleans())
            else P for g in groups]
    if extra is not None:
        args.insert(2, extra)
    if draw(st.integers(0, 15)) == 0:
        args = args[:-1] if draw(st.booleans()) else [*args, 0.5, 1.0]
    return airframe, name, args


EXTENSION = {a: quadgen.backends.extension(a) for a in ROTORS}
NUMPY = {a: quadgen.backends.numpy(a) for a in ROTORS}


@settings(max_examples=EXAMPLES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(calls())
def test_extension_never_crashes_and_matches_numpy(call):
    airframe, name, args = call
    ext, ref = EXTENSION[airframe], NUMPY[airframe]
    same(outcome(lambda: ext[name](*args)), outcome(lambda: ref[name](*args)), dynamics=name in ("step", "rollout"))


@pytest.mark.skipif(os.environ.get("QUADGEN_ASAN") != "1", reason="only under make asan-test")
def test_running_the_sanitized_extension():
    import quadgen._ext_hexa
    import quadgen._ext_plus

    assert "build/asan" in quadgen._ext_plus.__file__ and "build/asan" in quadgen._ext_hexa.__file__
