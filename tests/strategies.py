"""Hypothesis strategies for states, inputs and parameters: large angles and rates included."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st

# Subnormal inputs lose relative precision in any float64 arithmetic; they are not the test's subject.
finite = dict(allow_nan=False, allow_infinity=False, allow_subnormal=False)


angle = st.floats(-2 * math.pi, 2 * math.pi, **finite)
# Pitch away from gimbal lock, |cos θ2| ≥ 0.05, or near it: θ2 = ±(π/2 − d), cos θ2 = ±sin d, with
# d above the runtime's guard (|cos θ2| ≥ 1e-6).
pitch = angle.filter(lambda a: abs(math.cos(a)) >= 0.05)
near_gimbal_lock = st.tuples(st.sampled_from([-1.0, 1.0]), st.floats(2e-6, 0.05)).map(
    lambda sd: sd[0] * (math.pi / 2 - sd[1]))


def state(near_gimbal: bool = False):
    return st.tuples(
        *[st.floats(-100, 100, **finite)] * 3,  # position
        *[st.floats(-30, 30, **finite)] * 3,  # velocity
        angle, near_gimbal_lock if near_gimbal else pitch, angle,  # yaw, pitch, roll
        *[st.floats(-40, 40, **finite)] * 3,  # body rates
    ).map(np.array)


inputs = st.tuples(*[st.floats(-0.5, 0.5, **finite)] * 3, st.floats(0, 30, **finite)).map(np.array)
def rotor_speeds(rotors: int = 4):
    return st.tuples(*[st.floats(0, 3000, **finite)] * rotors).map(np.array)
params = st.tuples(
    st.floats(0.01, 5),  # m
    st.floats(0, 20, **finite),  # g
    st.floats(0.02, 1),  # l
    st.floats(1e-9, 1e-4),  # k_f
    st.floats(1e-11, 1e-6),  # k_m
    *[st.floats(1e-6, 1e-1)] * 3,  # J1, J2, J3
).map(np.array)


def points(count: int, near_gimbal: bool = False, rotors: int = 4):
    """`count` points (x, u, p, sigma) as stacked arrays, so one example tests a batch; sigma for
    an airframe of `rotors` rotors."""
    point = st.tuples(state(near_gimbal), inputs, params, rotor_speeds(rotors))
    return st.lists(point, min_size=count, max_size=count).map(lambda ps: tuple(np.stack(c) for c in zip(*ps)))
