"""Oracles computed here from first principles, never from the code under test, each for a wrong
one-line change that every other test let through:

- the mixer's inverse (W⁻¹, or W⁺ beyond four rotors) of every airframe, in every target that
  exports it, against numpy.linalg.pinv of a W built here from the rotors' positions and spins in
  the airframe's TOML file (notes 1.2-1.3);
- the LQR gain, continuous and discrete, against SciPy's Riccati solvers on the A and B the notes
  print (1.5), discretized here;
- vehicles with different rotor limits in one closed-loop call, against the NumPy backend's
  closed loop and against each vehicle flown alone, on the notes' model and on x_full (whose
  limits clip commanded rotor speeds);
- the rotation R01 of every airframe, in every backend, the C library and JavaScript: from the
  Euler angles against the product of elementary rotations Rz(θ1) Ry(θ2) Rx(θ3) (the notes' Z-Y-X
  convention, 1.4); from a quaternion (x_full) against its own action v ↦ q ⊗ (0, v) ⊗ q*, and at
  the quaternion of Euler angles against the same product.
"""

import ctypes
import math
import shutil
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import quadgen
from conftest import flown_by_control
from quadgen import control
from quadgen.codegen import RUNTIME_BACKENDS

ROOT = Path(__file__).resolve().parents[1]
AIRFRAME_FILES = sorted((ROOT / "src" / "quadgen" / "airframe").glob("*.toml"))
AIRFRAMES = [path.stem for path in AIRFRAME_FILES]
# Each airframe's vehicle: the parameters whose scale its test takes (k_f, k_m, l vary below).
PRESETS = {"plus": "hummingbird", "x": "crazyflie", "hexa": "firefly", "x_full": "crazyflie_full"}
F64 = ctypes.POINTER(ctypes.c_double)
F32 = ctypes.POINTER(ctypes.c_float)


def mixer_of(table: dict, l: float, k_f: float, k_m: float) -> np.ndarray:
    """W (4, n), u = W σ², from an airframe file's [[rotor]] tables: rotor i at l·(xᵢ, yᵢ, zᵢ)
    pushes k_f σᵢ² along body −z, a torque l·rᵢ × (0, 0, −k_f σᵢ²) = k_f l (−yᵢ, xᵢ, 0) σᵢ²;
    its reaction about body z is −k_m σᵢ² spinning clockwise seen from above, +k_m σᵢ²
    anticlockwise (rotors 1 and 3 of the notes' plus spin clockwise: τz = k_m(σ2² + σ4² − σ1² − σ3²))."""
    columns = []
    for rotor in table["rotor"]:
        if "angle" in rotor:
            x, y = math.cos(math.radians(rotor["angle"])), math.sin(math.radians(rotor["angle"]))
        else:
            x, y, _ = rotor["position"]
        reaction = {"clockwise": -k_m, "anticlockwise": k_m}[rotor["spin"]]
        columns.append([-k_f * l * y, k_f * l * x, reaction, k_f])
    return np.array(columns).T


def airframe_table(name: str) -> dict:
    return tomllib.loads((ROOT / "src" / "quadgen" / "airframe" / f"{name}.toml").read_text())


def parameter_sets(name: str, rng) -> list[np.ndarray]:
    """The airframe's preset and two with l, k_f and k_m scaled apart (so that no entry of W⁻¹
    is right by an accident of the preset's ratios)."""
    preset = quadgen.Params.preset(PRESETS[name]).array
    sets = [preset]
    for _ in range(2):
        scaled = preset.copy()
        scaled[2:5] *= rng.uniform(0.3, 3.0, 3)  # l, k_f, k_m
        sets.append(scaled)
    return sets


def commands(p: np.ndarray, rng, count: int = 12) -> np.ndarray:
    """Inputs (count, 4) about hover, each torque up to a tenth of what the hover thrust can make,
    every σ² = W⁺u positive (so that the rotor speeds exist too)."""
    weight = p[0] * p[1]
    scale = np.array([p[2] * weight, p[2] * weight, p[4] / p[3] * weight, weight])
    return np.array([0, 0, 0, weight]) + rng.uniform(-0.1, 0.1, (count, 4)) * scale


def assert_inverse(got: np.ndarray, W: np.ndarray, U: np.ndarray, rtol: float, label: str) -> None:
    """got (N, n) is pinv(W) u for each row u of U, to rtol of the sizes of its terms."""
    inverse = np.linalg.pinv(W)
    expected = U @ inverse.T
    size = np.abs(U) @ np.abs(inverse).T
    assert np.all(np.abs(got - expected) <= rtol * size), (label, np.max(np.abs(got - expected) / size))


# --- the mixer's inverse ------------------------------------------------------------------------


@pytest.mark.parametrize("backend", RUNTIME_BACKENDS)
@pytest.mark.parametrize("name", AIRFRAMES)
def test_each_backends_mixer_inverse_is_the_inverse_of_the_airframes_W(backend, name):
    model = quadgen.load(backend, airframe=name)
    rng = np.random.default_rng(AIRFRAMES.index(name))
    for p in parameter_sets(name, rng):
        W = mixer_of(airframe_table(name), l=p[2], k_f=p[3], k_m=p[4])
        U = commands(p, rng)
        squares = np.asarray(model.rotor_speed_squares_from_inputs(U, p))
        assert_inverse(squares, W, U, 1e-13, f"{backend} {name} W⁺u")
        assert_inverse(np.asarray(model.rotor_speeds_from_inputs(U, p)) ** 2, W, U, 1e-12, f"{backend} {name} σ")
        sigma = rng.uniform(0, 3000, (5, W.shape[1]))
        mixed = np.asarray(model.inputs_from_rotor_speeds(sigma, p))
        assert np.allclose(mixed, (sigma**2) @ W.T, rtol=1e-14, atol=1e-14 * np.abs(W).max() * 3000**2), name


@pytest.fixture(scope="module")
def c_libraries(tmp_path_factory):
    """Each airframe's double C library and its float firmware, one shared object each."""
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    folder = tmp_path_factory.mktemp("oracle-c")
    built = {}
    for name in AIRFRAMES:
        library = folder / f"lib{name}.so"
        subprocess.run(["gcc", "-std=c99", "-O2", "-shared", "-fPIC", str(ROOT / f"generated/c/{name}.c"),
                        str(ROOT / f"generated/firmware/{name}.c"), "-lm", "-o", str(library)], check=True,
                       capture_output=True)
        built[name] = ctypes.CDLL(str(library))
    return built


@pytest.mark.parametrize("name", AIRFRAMES)
def test_the_c_librarys_and_the_firmwares_mixer_inverse_is_the_inverse_of_the_airframes_W(name, c_libraries):
    library = c_libraries[name]
    rng = np.random.default_rng(10 + AIRFRAMES.index(name))
    for p in parameter_sets(name, rng):
        W = mixer_of(airframe_table(name), l=p[2], k_f=p[3], k_m=p[4])
        rotors = W.shape[1]
        U = np.ascontiguousarray(commands(p, rng))
        out = np.empty((len(U), rotors))
        library[f"quadgen_{name}_rotor_speed_squares_from_inputs_batch"](
            ctypes.c_size_t(len(U)), U.ctypes.data_as(F64), ctypes.c_size_t(4), p.ctypes.data_as(F64),
            ctypes.c_size_t(0), out.ctypes.data_as(F64))
        assert_inverse(out, W, U, 1e-13, f"C {name}")
        # the firmware in float: σ = √(W⁺u) unclipped, each within float's rounding of the terms
        speeds = np.empty((len(U), rotors), dtype=np.float32)
        function = library[f"quadgen_{name}_f32_rotor_speeds_from_inputs"]
        function.argtypes = [F32, F32, ctypes.c_float, ctypes.c_float, F32]
        function.restype = ctypes.c_uint
        p32 = np.ascontiguousarray(p, dtype=np.float32)
        for row, u in zip(speeds, U.astype(np.float32)):
            assert function(u.ctypes.data_as(F32), p32.ctypes.data_as(F32), 0.0, math.inf, row.ctypes.data_as(F32)) == 0
        assert_inverse(speeds.astype(float) ** 2, W, U, 3e-6, f"firmware {name}")


@pytest.mark.skipif(shutil.which("node") is None, reason="needs Node.js")
@pytest.mark.parametrize("name", AIRFRAMES)
def test_the_javascript_mixer_inverse_is_the_inverse_of_the_airframes_W(name):
    from test_javascript import node

    rng = np.random.default_rng(20 + AIRFRAMES.index(name))
    script = ROOT / "generated" / "javascript" / f"{name}.js"
    for p in parameter_sets(name, rng):
        W = mixer_of(airframe_table(name), l=p[2], k_f=p[3], k_m=p[4])
        U = commands(p, rng)
        got = node([["rotor_speed_squares_from_inputs", list(u), list(p)] for u in U], script)
        assert_inverse(np.array(got, dtype=float), W, U, 1e-13, f"JavaScript {name}")


# --- the LQR gain -------------------------------------------------------------------------------


def notes_linearization(p: quadgen.Params) -> tuple[np.ndarray, np.ndarray]:
    """A and B at hover (θ1 = 0), as the notes print them (1.5): the same for every airframe, in u."""
    A = np.zeros((12, 12))
    A[0, 3] = A[1, 4] = A[2, 5] = 1.0
    A[3, 7], A[4, 8] = -p.g, p.g
    A[6, 11] = A[7, 10] = A[8, 9] = 1.0
    B = np.zeros((12, 4))
    B[5, 3] = -1.0 / p.m
    B[9, 0], B[10, 1], B[11, 2] = 1.0 / p.J1, 1.0 / p.J2, 1.0 / p.J3
    return A, B


def zero_order_hold(A, B, dt):
    """(Ad, Bd) = (e^{A dt}, ∫₀^dt e^{Aτ} dτ B), from the exponential of [[A, B], [0, 0]] dt."""
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A * dt, B * dt
    exponential = scipy.linalg.expm(block)
    return exponential[:n, :n], exponential[:n, n:]


@pytest.mark.parametrize("dt", [None, 0.002, 0.02])
@pytest.mark.parametrize("preset", sorted(name for airframe, name in PRESETS.items() if flown_by_control(airframe)))
def test_the_lqr_gain_is_scipys_riccati_gain(preset, dt):
    model, p = quadgen.vehicle(preset, "numpy")
    Q, R = control.bryson(model, p)  # the weights are the design's input; the gain is under test
    design = control.lqr(model, p, Q, R, dt)
    A, B = notes_linearization(p)
    if dt is None:
        P = scipy.linalg.solve_continuous_are(A, B, Q, R)
        K = np.linalg.solve(R, B.T @ P)
    else:
        A, B = zero_order_hold(A, B, dt)
        P = scipy.linalg.solve_discrete_are(A, B, Q, R)
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    # each row of K (an input's) to 1e-8 of that row's largest gain: the solvers' own agreement
    scale = np.abs(K).max(axis=1, keepdims=True)
    assert np.all(np.abs(design.K - K) <= 1e-8 * scale), np.max(np.abs(design.K - K) / scale)
    assert np.allclose(design.P, P, rtol=1e-8, atol=1e-8 * np.abs(P).max())


@pytest.mark.parametrize("dt", [None, 0.002, 0.02])
@pytest.mark.parametrize("preset", sorted(name for airframe, name in PRESETS.items() if not flown_by_control(airframe)))
def test_a_variants_lqr_gain_is_scipys_riccati_gain(preset, dt):
    """A variant's design is in its error coordinates: its A_e, B_e are the design's own (held to
    finite differences of f in test_variant_control), discretized here; the gain is under test."""
    model, p = quadgen.vehicle(preset, "numpy")
    Q, R = control.bryson(model, p)
    design = control.lqr(model, p, Q, R, dt)
    A, B = control.discrete.error_linearization(model, design.x_ref, design.u_ref, p)
    if dt is None:
        P = scipy.linalg.solve_continuous_are(A, B, Q, R)
        K = np.linalg.solve(R, B.T @ P)
    else:
        A, B = zero_order_hold(A, B, dt)
        P = scipy.linalg.solve_discrete_are(A, B, Q, R)
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    scale = np.abs(K).max(axis=1, keepdims=True)
    assert np.all(np.abs(design.K - K) <= 1e-8 * scale), np.max(np.abs(design.K - K) / scale)
    assert np.allclose(design.P, P, rtol=1e-8, atol=1e-8 * np.abs(P).max())


# --- rotor limits per vehicle in the closed loop ------------------------------------------------


@pytest.mark.parametrize("backend", RUNTIME_BACKENDS)
@pytest.mark.parametrize("preset", ["crazyflie", "crazyflie_full"])
def test_vehicles_with_their_own_rotor_limits_fly_as_the_numpy_loop_and_as_each_alone(preset, backend):
    """Three Crazyflies 1 m off their setpoint in one call, each with other rotor limits: wide
    (never saturated after the start), tight above hover (saturated for long) and tight below;
    every backend's flight is the NumPy backend's (a batched Python loop), and each vehicle's is
    its own flight alone with its limits. On x_full the limits clip the commanded speeds."""
    model, p = quadgen.vehicle(preset, backend)
    design = control.lqr(model, p)
    commands_speeds = model.metadata.INPUTS == "rotor speeds"
    hover = float(design.u_ref[0] if commands_speeds else model.rotor_speeds_from_inputs(design.u_ref, p)[0])
    limits = np.array([[0.0, 3000.0], [0.8 * hover, 1.03 * hover], [0.97 * hover, 1.5 * hover]])
    x0 = np.tile(design.x_ref, (3, 1))
    x0[:, 0] += 1.0
    x0[:, 2] += [0.0, -0.5, 0.5]
    steps, dt = 400, 0.004
    flight = model.closed_loop(x0, design, dt, p, steps, rotor_limits=limits)
    reference = quadgen.load("numpy", airframe=model.model_name).closed_loop(x0, design, dt, p, steps,
                                                                             rotor_limits=limits)
    counts = flight.saturated.sum(axis=-1)
    assert np.array_equal(counts, reference.saturated.sum(axis=-1)), (counts, reference.saturated.sum(axis=-1))
    assert np.allclose(flight.x[..., :3], reference.x[..., :3], rtol=0, atol=1e-9)
    assert counts[0] < counts[1] and counts[0] < counts[2] and len(set(counts)) == 3, counts
    for i in range(3):
        alone = model.closed_loop(x0[i], design, dt, p, steps, rotor_limits=limits[i])
        assert alone.saturated.sum() == counts[i], i
        assert np.allclose(alone.x[:, :3], flight.x[i, :, :3], rtol=0, atol=1e-12), i
    metrics = model.flight_metrics(x0, design, dt, p, steps, 0.05, rotor_limits=limits)
    assert np.allclose(metrics.saturation_time, counts * dt, rtol=1e-12)


# --- the rotation -------------------------------------------------------------------------------


def euler_rotation(theta1: float, theta2: float, theta3: float) -> np.ndarray:
    """R01 = Rz(θ1) Ry(θ2) Rx(θ3): yaw, then pitch, then roll (Z-Y-X), body to world (notes 1.4)."""
    def about(axis: int, angle: float) -> np.ndarray:
        c, s = math.cos(angle), math.sin(angle)
        i, j = [k for k in range(3) if k != axis]
        R = np.eye(3)
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
        return R if axis != 1 else R.T  # about y the sine's sign turns: z × x = y

    return about(2, theta1) @ about(1, theta2) @ about(0, theta3)


def euler_angles(count: int = 40) -> np.ndarray:
    """(count, 3) angles θ1, θ2, θ3: yaw and roll anywhere, pitch short of gimbal lock."""
    rng = np.random.default_rng(31)
    angles = rng.uniform(-math.pi, math.pi, (count, 3))
    angles[:, 1] = rng.uniform(-1.5, 1.5, count)
    return angles


def product(a, b):
    """The Hamilton product a ⊗ b of quaternions (w, x, y, z), scalar first."""
    (aw, ax, ay, az), (bw, bx, by, bz) = a, b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def quaternion_rotation(q: np.ndarray) -> np.ndarray:
    """R(q) column by column: the body axis e_j turned by q, vec(q ⊗ (0, e_j) ⊗ q*), for a unit q."""
    conjugate = q * np.array([1.0, -1.0, -1.0, -1.0])
    return np.column_stack([product(product(q, np.r_[0.0, axis]), conjugate)[1:] for axis in np.eye(3)])


def euler_quaternion(theta1: float, theta2: float, theta3: float) -> np.ndarray:
    """The unit quaternion of Rz(θ1) Ry(θ2) Rx(θ3): the three half-angle rotations composed in that order."""
    def about(axis: int, angle: float) -> np.ndarray:
        return np.r_[math.cos(angle / 2), math.sin(angle / 2) * np.eye(3)[axis]]

    return product(product(about(2, theta1), about(1, theta2)), about(0, theta3))


def test_the_elementary_rotations_are_the_notes_R01():
    """The formula of this file against the matrix the notes print (1.4), entry by entry."""
    t1, t2, t3 = 0.3, -0.7, 1.1
    c1, s1, c2, s2, c3, s3 = math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2), math.cos(t3), math.sin(t3)
    printed = np.array([[c1 * c2, c1 * s2 * s3 - s1 * c3, c1 * s2 * c3 + s1 * s3],
                        [s1 * c2, s1 * s2 * s3 + c1 * c3, s1 * s2 * c3 - c1 * s3],
                        [-s2, c2 * s3, c2 * c3]])
    assert np.allclose(euler_rotation(t1, t2, t3), printed, rtol=0, atol=1e-15)


def test_the_quaternion_rotation_of_this_file_turns_as_the_elementary_rotations():
    """The two formulas of this file agree: the quaternion of Euler angles turns as their R01."""
    for angles in euler_angles():
        assert np.allclose(quaternion_rotation(euler_quaternion(*angles)), euler_rotation(*angles), rtol=0, atol=1e-15)


def rotation_cases(name: str) -> tuple[np.ndarray, np.ndarray]:
    """States of the airframe's model (random positions, rates, rotor speeds) and the R01 of each,
    computed here. Euler angles: Rz(θ1) Ry(θ2) Rx(θ3). A quaternion: R(q) of random unit
    quaternions by the quaternion's action, and of the quaternions of Euler angles by the same
    product of elementary rotations, so that a transposed R, or a quaternion read in another order
    (x, y, z, w), fails both."""
    model = quadgen.load("numpy", airframe=name)
    rng = np.random.default_rng(32 + AIRFRAMES.index(name))
    x = rng.uniform(-3, 3, (80, len(model.state_names)))
    angles = euler_angles(80)
    if model.attitude == "euler-zyx":
        x[:, [model.state_names.index(f"theta{i}") for i in (1, 2, 3)]] = angles
        return x, np.array([euler_rotation(*row) for row in angles])
    random = rng.normal(size=(40, 4))
    random /= np.linalg.norm(random, axis=1, keepdims=True)
    quaternions = np.r_[random, [euler_quaternion(*row) for row in angles[40:]]]
    x[:, [model.state_names.index(name_) for name_ in model.metadata.UNIT_NORM[0]]] = quaternions
    return x, np.r_[[quaternion_rotation(q) for q in random], [euler_rotation(*row) for row in angles[40:]]]


@pytest.mark.parametrize("backend", RUNTIME_BACKENDS)
@pytest.mark.parametrize("name", AIRFRAMES)
def test_each_backends_rotation_is_the_one_computed_here(backend, name):
    model = quadgen.load(backend, airframe=name)
    x, expected = rotation_cases(name)
    assert np.allclose(model.rotation(x), expected, rtol=0, atol=1e-14)
    assert np.allclose(model.rotation(x[0]), expected[0], rtol=0, atol=1e-14)


@pytest.mark.parametrize("name", AIRFRAMES)
def test_the_c_librarys_rotation_is_the_one_computed_here(name, c_libraries):
    x, expected = rotation_cases(name)
    x = np.ascontiguousarray(x)
    out = np.empty((len(x), 3, 3))
    c_libraries[name][f"quadgen_{name}_rotation_batch"](ctypes.c_size_t(len(x)), x.ctypes.data_as(F64),
                                                        ctypes.c_size_t(x.shape[1]), out.ctypes.data_as(F64))
    assert np.allclose(out, expected, rtol=0, atol=1e-14)


@pytest.mark.skipif(shutil.which("node") is None, reason="needs Node.js")
@pytest.mark.parametrize("name", AIRFRAMES)
def test_the_javascript_rotation_is_the_one_computed_here(name):
    from test_javascript import node

    x, expected = rotation_cases(name)
    got = node([["rotation", list(row)] for row in x], ROOT / "generated" / "javascript" / f"{name}.js")
    assert np.allclose(np.array(got, dtype=float).reshape(expected.shape), expected, rtol=0, atol=1e-14)
