"""Every airframe's generated model: its mixer W against the physics written here (r × F and the
reaction torques, from positions typed in this file, not read from the airframe files), W W⁺ = I,
the allocation reproducing u, W⁺u orthogonal to the null space of W, the Crazyflie firmware's
power distribution, and the models side by side in one process."""

import math

import numpy as np
import pytest

import quadgen
from quadgen import Params
from quadgen.codegen import RUNTIME_BACKENDS
from quadgen.errors import ParamsError

# Positions in units of l (body frame: x forward, y right, z down) and spins (+1 clockwise seen
# from above), as the notes, Bitcraze's firmware and RotorS's firefly.xacro give them.
DIAGONAL = 1 / math.sqrt(2)
GEOMETRY = {
    "plus": ([(1, 0), (0, 1), (-1, 0), (0, -1)], [1, -1, 1, -1]),
    # M1 front-right, M2 rear-right, M3 rear-left, M4 front-left; M1, M3 anticlockwise.
    "x": ([(DIAGONAL, DIAGONAL), (-DIAGONAL, DIAGONAL), (-DIAGONAL, -DIAGONAL), (DIAGONAL, -DIAGONAL)], [-1, 1, -1, 1]),
    # firefly.xacro's rotors 0..5 at 30°, 90°, 150°, −150°, −90°, −30° from x towards y LEFT.
    "hexa": ([(math.cos(math.radians(d)), -math.sin(math.radians(d))) for d in (30, 90, 150, -150, -90, -30)],
             [-1, 1, -1, 1, -1, 1]),
}
P = Params.preset("hummingbird").array  # raw arrays carry no airframe: every model takes them
L, K_F, K_M = P[2], P[3], P[4]


def physics_W(name):
    """u = W σ²: rotor i pushes k_f σi² along body −z at l rᵢ, torque l rᵢ × F, and its drag
    turns the body against its spin: −spin k_m σi² about body z."""
    positions, spins = GEOMETRY[name]
    columns = []
    for (x, y), spin in zip(positions, spins):
        force = np.array([0.0, 0.0, -K_F])
        torque = np.cross(L * np.array([x, y, 0.0]), force) + [0.0, 0.0, -spin * K_M]
        columns.append([*torque, K_F])
    return np.array(columns).T


def generated_W(model):
    """W read off the generated mixer: u at σ = e_i is W's column i."""
    return model.inputs_from_rotor_speeds(np.eye(model.rotor_count), P).T


def generated_inverse(model):
    """W⁻¹ (or W⁺) read off the generated inverse: σ² at u = e_j is its column j."""
    return model.rotor_speed_squares_from_inputs(np.eye(4), P).T


@pytest.fixture(scope="module", params=[(b, a) for a in GEOMETRY for b in RUNTIME_BACKENDS], ids="-".join)
def model(request):
    backend, airframe = request.param
    return quadgen.load(backend, airframe=airframe)


def test_the_models_are_installed_side_by_side_with_their_airframes():
    assert set(quadgen.airframes()) >= set(GEOMETRY)
    for name, (positions, spins) in GEOMETRY.items():
        model = quadgen.load(airframe=name)
        assert model.airframe.name == name and model.rotor_count == len(spins)
        np.testing.assert_allclose(model.airframe.positions[:, :2], positions, atol=1e-15)
        np.testing.assert_array_equal(model.airframe.spins, spins)
        assert model.rotor_speed_names == tuple(f"sigma{i}" for i in range(1, len(spins) + 1))
    assert [r.label for r in quadgen.load(airframe="x").airframe.rotors] == ["M1", "M2", "M3", "M4"]


def test_W_is_the_physics_and_its_inverse_a_right_inverse(model):
    W = generated_W(model)
    np.testing.assert_allclose(W, physics_W(model.model_name), rtol=1e-14, atol=1e-14 * K_F * L)
    np.testing.assert_allclose(W @ generated_inverse(model), np.eye(4), rtol=0, atol=1e-12)


def test_the_allocation_reproduces_u_and_is_the_least_squares_one(model):
    """Feasible commands near hover: W (W⁺u) = u; for more than four rotors W⁺u has no part in
    the null space of W (it is the σ² of least norm making u)."""
    rng = np.random.default_rng(1)
    hover = model.hover_input(P)
    U = hover + rng.uniform(-0.05, 0.05, (50, 4)) * [L * hover[3] / 4] * 3 + [0.0]
    U[:, 2] *= K_M / (K_F * L)  # yaw torques of the size the drag can make
    squares = model.rotor_speed_squares_from_inputs(U, P)
    assert (squares > 0).all()
    np.testing.assert_allclose(squares @ physics_W(model.model_name).T, U, rtol=1e-12, atol=1e-12 * hover[3])
    _, _, rows = np.linalg.svd(physics_W(model.model_name))
    null_space = rows[4:]
    assert null_space.shape == (model.rotor_count - 4, model.rotor_count)
    scale = np.abs(squares).max()
    np.testing.assert_allclose(squares @ null_space.T, 0.0, atol=1e-12 * scale)
    sigma = model.rotor_speeds_from_inputs(U, P)
    np.testing.assert_allclose(model.inputs_from_rotor_speeds(sigma, P), U, rtol=1e-12, atol=1e-12 * hover[3])


def test_hover_needs_m_g_over_n_from_every_rotor(model):
    n = model.rotor_count
    sigma = model.rotor_speeds_from_inputs(model.hover_input(P), P)
    np.testing.assert_allclose(sigma, np.full(n, math.sqrt(P[0] * P[1] / (n * K_F))), rtol=1e-14)


def test_x_inverse_is_the_crazyflie_firmwares_power_distribution():
    """powerDistributionForceTorque of Bitcraze's firmware as a formula: motor i's thrust is
    T/4 + sx τx/(4a) + sy τy/(4a) + sz τz/(4c), a = l/√2, c = k_m/k_f, signs M1 (−, −, −),
    M2 (−, +, +), M3 (+, +, −), M4 (+, −, +), torques in the firmware's frame (x forward, y left,
    z up: τx as here, τy and τz negated); where no motor force is negative (it clamps those)."""
    model, p = quadgen.vehicle("crazyflie")
    assert model.model_name == "x"
    a, c = p.l / math.sqrt(2), p.k_m / p.k_f
    signs = np.array([(-1, -1, -1), (-1, 1, 1), (1, 1, -1), (1, -1, 1)])
    rng = np.random.default_rng(2)
    U = np.column_stack([rng.uniform(-2e-4, 2e-4, (400, 2)), rng.uniform(-2e-5, 2e-5, 400), rng.uniform(0.1, 0.5, 400)])
    firmware = U[:, :3] * [1, -1, -1]
    thrusts = U[:, 3:] / 4 + firmware[:, :2] @ signs[:, :2].T / (4 * a) + np.outer(firmware[:, 2], signs[:, 2]) / (4 * c)
    kept = (thrusts >= 0).all(axis=1)
    assert kept.sum() > 200
    np.testing.assert_allclose(p.k_f * model.rotor_speed_squares_from_inputs(U[kept], p), thrusts[kept],
                               rtol=1e-12, atol=1e-15)


def test_a_params_of_another_airframe_is_refused_naming_both():
    crazyflie = Params.preset("crazyflie")
    with pytest.raises(ParamsError, match="Params 'crazyflie' belongs to the airframe 'x', and this model is the "
                                          "'plus' airframe's"):
        quadgen.load(airframe="plus").f(np.zeros(12), np.zeros(4), crazyflie)
    with pytest.raises(ParamsError, match="belongs to the airframe 'x'"):
        quadgen.load("numpy", airframe="hexa").step(np.zeros(12), np.zeros(4), 0.01, crazyflie)
    mine = crazyflie.replace(airframe="", name="mine")  # a Params of no airframe fits every model
    np.testing.assert_array_equal(quadgen.load(airframe="plus").hover_input(mine), quadgen.load(airframe="x").hover_input(crazyflie))


def test_vehicle_is_the_preset_with_its_airframes_model():
    for preset, airframe in (("crazyflie", "x"), ("hummingbird", "plus")):
        model, params = quadgen.vehicle(preset, "numpy")
        assert (model.model_name, model.backend, params.name, params.airframe) == (airframe, "numpy", preset, airframe)


def test_an_unknown_airframe_is_one_line_naming_the_models():
    with pytest.raises(ValueError, match=r"no generated model 'octo'; the models are hexa, plus, x"):
        quadgen.load(airframe="octo")
    with pytest.raises(TypeError, match="airframe must be a model's name"):
        quadgen.load(airframe=quadgen.load().airframe)
