"""The derivation (derivation/quadrotor.py): every published result, and the steps' own properties."""

import random

import pytest
import sympy as sp

from derivation import quadrotor as q
from quadgen.check import check

# The notes' published results the issue asks to be compared, by the derived result they match.
PUBLISHED = {
    "tau_x", "tau_y", "tau_z", "thrust",  # 1.2
    "W",  # 1.3
    "R01", "f_rotors", "f_world", "f",  # 1.4
    "linear", "A_hover", "B_hover", "A_hover_yaw",  # 1.5
}


def test_every_published_result_is_compared(claims):
    assert {c.key for c in claims} == PUBLISHED


def test_every_published_result_equals_the_derivation(model, claims):
    verdicts = check(model.results, claims)
    failed = [v.explain() for v in verdicts if not v.ok]
    assert not failed, "\n".join(failed)


def result(model, key):
    return model.results[key].expr


def random_point(symbols, seed):
    rng = random.Random(seed)
    return {s: sp.Float(rng.uniform(0.3, 2.0) if s.is_positive else rng.uniform(-3, 3), 30) for s in symbols}


def test_mixer_inverse_is_exact(model):
    W, W_inv = result(model, "W"), result(model, "W_inv")
    assert (W * W_inv).applyfunc(sp.simplify) == sp.eye(4)


def test_torque_follows_the_lever_arm(model):
    # Rotor 1 sits on +x: speeding it up alone pitches the nose up (+τy), nothing about x.
    tau_x, tau_y = result(model, "tau_x"), result(model, "tau_y")
    sigma1 = model.symbols("sigma")[0]
    assert sp.diff(tau_y, sigma1) == 2 * q.k_f * q.l * sigma1
    assert sp.diff(tau_x, sigma1) == 0


def test_rotation_is_proper_and_yaw_turns_body_x(model):
    R = result(model, "R01")
    assert (R.T * R).applyfunc(sp.simplify) == sp.eye(3)
    assert sp.simplify(R.det()) == 1
    level = R.xreplace({q.theta2: 0, q.theta3: 0})
    assert level[:, 0] == sp.Matrix([sp.cos(q.theta1), sp.sin(q.theta1), 0])


def test_euler_rate_map_inverts_the_kinematics(model):
    E, S = result(model, "E"), result(model, "S")
    assert (E * S).applyfunc(sp.simplify) == sp.eye(3)
    assert result(model, "det_E") == -sp.cos(q.theta2)


def test_euler_rate_map_is_singular_at_gimbal_lock(model):
    E = result(model, "E").xreplace({q.theta2: sp.pi / 2})
    assert E.rank() == 2
    assert sp.limit(result(model, "S")[0, 1].xreplace({q.theta3: sp.pi / 4}), q.theta2, sp.pi / 2, "-") == sp.oo


def test_angular_velocity_matches_the_rotation_rate(model):
    # Independent of E: the body rates are the axial vector of Rᵀ Ṙ along any trajectory θ(t).
    t = sp.Symbol("t")
    path = {q.theta1: sp.sin(t), q.theta2: t**2 / 3, q.theta3: 2 * t}
    R = result(model, "R01").xreplace(path)
    skew = R.T * R.diff(t)
    w_true = sp.Matrix([skew[2, 1], skew[0, 2], skew[1, 0]])
    theta_dot = sp.Matrix([path[a].diff(t) for a in (q.theta1, q.theta2, q.theta3)])
    w_from_E = result(model, "E").xreplace(path) * theta_dot
    for value in (0.1, 0.7, -1.3):
        difference = (w_true - w_from_E).evalf(30, subs={t: value})
        assert max(abs(d) for d in difference) < 1e-25


def test_hover_input_holds_hover_at_any_yaw_and_position(model):
    u_star = result(model, "hover_input")
    assert u_star == sp.Matrix([0, 0, 0, q.m * q.g])
    at_hover = {**q.hover_state(), **dict(zip(q.U, u_star))}
    point = random_point([q.q1, q.q2, q.q3, q.theta1], seed=1)
    assert model.f.xreplace(at_hover).xreplace(point).applyfunc(sp.simplify) == sp.zeros(12, 1)


def test_hover_rotor_speeds_are_positive_and_produce_the_hover_input(model):
    speeds = result(model, "hover_rotor_speeds")
    assert all(s.is_positive for s in speeds)
    u = result(model, "W") * speeds.applyfunc(lambda s: s**2)
    assert (u - result(model, "hover_input")).applyfunc(sp.simplify) == sp.zeros(4, 1)


def test_jacobians_are_functions_of_any_point(model):
    A, B = model.function("A").expr, model.function("B").expr
    assert A.shape == (12, 12) and B.shape == (12, 4)
    # Off hover the attitude couples into the thrust direction: ∂v̇3/∂θ2 = u4 s2 c3 / m.
    assert sp.simplify(A[5, 7] - q.u4 * sp.sin(q.theta2) * sp.cos(q.theta3) / q.m) == 0


@pytest.mark.parametrize("group, names", [
    ("x", ["q1", "q2", "q3", "v1", "v2", "v3", "theta1", "theta2", "theta3", "w1", "w2", "w3"]),
    ("u", ["u1", "u2", "u3", "u4"]),
    ("p", ["m", "g", "l", "k_f", "k_m", "J1", "J2", "J3"]),
])
def test_order_is_the_notes(model, group, names):
    assert list(model.names(group)) == names
