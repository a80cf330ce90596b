"""The quadrotor's equations of motion, derived from first principles, step by step like the notes.

Each function is one step of the chapter "Quadrotor Dynamics" and cites its section. Nothing of
the notes' results is typed in here: the only inputs are the rotor geometry, the frames (world z
down, Z-Y-X Euler angles) and Newton–Euler. `derivation/notes.py` holds what the notes publish;
`quadgen check` compares the two.

Conventions (README of the notes): state x = (q, v, θ, w) — world position, world velocity, Euler
angles (θ1 yaw, θ2 pitch, θ3 roll), body rates; input u = (τx, τy, τz, thrust); parameters
p = (m, g, l, k_f, k_m, J1, J2, J3).
"""

from __future__ import annotations

import sympy as sp

from quadgen import airframe as airframes
from quadgen.airframe import Airframe, Rotor
from quadgen.linearize import deviation, jacobians, solve_equilibrium
from quadgen.model import Function, Model, Steps, Variable

# --- symbols, in the notes' names and order ---------------------------------------------------

q1, q2, q3 = sp.symbols("q1:4", real=True)
v1, v2, v3 = sp.symbols("v1:4", real=True)
theta1, theta2, theta3 = sp.symbols("theta1:4", real=True)
w1, w2, w3 = sp.symbols("w1:4", real=True)
u1, u2, u3, u4 = sp.symbols("u1:5", real=True)
m, g, l, k_f, k_m = sp.symbols("m g l k_f k_m", positive=True)
J1, J2, J3 = sp.symbols("J1:4", positive=True)

STATES = (
    Variable(q1, "m", "position, world x"),
    Variable(q2, "m", "position, world y"),
    Variable(q3, "m", "position, world z (down)"),
    Variable(v1, "m/s", "velocity, world x"),
    Variable(v2, "m/s", "velocity, world y"),
    Variable(v3, "m/s", "velocity, world z (down)"),
    Variable(theta1, "rad", "yaw, Z-Y-X Euler angle about world z"),
    Variable(theta2, "rad", "pitch, Z-Y-X Euler angle about the intermediate y"),
    Variable(theta3, "rad", "roll, Z-Y-X Euler angle about body x"),
    Variable(w1, "rad/s", "angular rate about body x"),
    Variable(w2, "rad/s", "angular rate about body y"),
    Variable(w3, "rad/s", "angular rate about body z"),
)
INPUTS = (
    Variable(u1, "N*m", "torque about body x"),
    Variable(u2, "N*m", "torque about body y"),
    Variable(u3, "N*m", "torque about body z"),
    Variable(u4, "N", "total thrust, along body -z"),
)
# Standard gravity (CGPM 1901), a parameter set's g unless it gives its own.
STANDARD_GRAVITY = 9.80665
PARAMS = (
    Variable(m, "kg", "mass", "positive"),
    Variable(g, "m/s^2", "gravitational acceleration", "nonnegative", default=STANDARD_GRAVITY),
    Variable(l, "m", "arm length, centre to rotor axis", "positive"),
    Variable(k_f, "N/(rad/s)^2", "thrust coefficient", "positive"),
    Variable(k_m, "N*m/(rad/s)^2", "reaction-torque coefficient", "positive"),
    Variable(J1, "kg*m^2", "moment of inertia about body x", "positive"),
    Variable(J2, "kg*m^2", "moment of inertia about body y", "positive"),
    Variable(J3, "kg*m^2", "moment of inertia about body z", "positive"),
)

FRAMES = """\
World frame: z points down, so gravity is +g along z and thrust enters as −u4. Euler angles
Z-Y-X: R01 = Rz(θ1) Ry(θ2) Rx(θ3) maps body vectors to the world (θ1 yaw, θ2 pitch, θ3 roll);
θ̇ = S(θ) w is singular where cos θ2 = 0. The notes' picture of the body axes and rotors is lost:
their layout, "plus", is inferred from their torques τx, τy, τz of 1.2. The notes write c_i, s_i
for cos θi, sin θi; so does this report."""


def rotor_speed_symbols(airframe: Airframe) -> tuple[sp.Symbol, ...]:
    return sp.symbols(f"sigma1:{airframe.rotor_count + 1}", nonnegative=True)


def conventions(airframe: Airframe) -> str:
    """The frames, then this airframe's rotors as the report states them."""
    spin = {+1: "clockwise", -1: "anticlockwise"}
    rotors = "; ".join(
        f"{i} ({r.label or i}) at l·({', '.join(f'{c:.4g}' for c in r.position[:2])}, 0), {spin[r.spin]}"
        for i, r in enumerate(airframe.rotors, 1))
    return (f"{FRAMES}\n\nAirframe {airframe.name!r} ({airframe.description or airframe.source}): rotors "
            f"in the body frame (x forward, y right, z down), spin seen from above (a clockwise rotor's "
            f"reaction torque is −k_m σ² about body z): {rotors}.")


X = sp.Matrix([v.symbol for v in STATES])
U = sp.Matrix([v.symbol for v in INPUTS])
E3 = sp.Matrix([0, 0, 1])


def rotor_position(rotor: Rotor) -> sp.Matrix:
    """Where a rotor sits, l times its position in units of l; exact where it was given by an
    angle (degrees from body x towards body y)."""
    if rotor.angle is not None:
        angle = sp.pi * sp.Rational(rotor.angle.numerator, rotor.angle.denominator) / 180
        return l * sp.Matrix([sp.cos(angle), sp.sin(angle), 0])
    return l * sp.Matrix([sp.nsimplify(c, rational=True) for c in rotor.position])


# --- 1.2 forces and torques ------------------------------------------------------------------

def rotor_forces(airframe: Airframe) -> tuple[sp.Matrix, sp.Matrix]:
    """Total rotor force and torque in the body frame, as functions of the rotor speeds (1.2).

    Rotor i pushes with k_f σi² along body −z at r_i, so it adds r_i × F_i; the air's drag on its
    blades adds a reaction torque k_m σi² against its spin (+1: clockwise seen from above, i.e.
    about +body z, so the reaction is about −z). Returns (f_rotors, τ).
    """
    force = sp.zeros(3, 1)
    torque = sp.zeros(3, 1)
    for rotor, s in zip(airframe.rotors, rotor_speed_symbols(airframe)):
        thrust_i = -k_f * s**2 * E3
        force += thrust_i
        torque += rotor_position(rotor).cross(thrust_i) - rotor.spin * k_m * s**2 * E3
    return force, torque


# --- 1.3 inputs ------------------------------------------------------------------------------

def mixer(force: sp.Matrix, torque: sp.Matrix, sigma: tuple[sp.Symbol, ...]) -> tuple[sp.Matrix, sp.Matrix]:
    """W, the Jacobian of (τx, τy, τz, thrust) with respect to (σ1², …, σn²), and its inverse
    (1.3): W⁻¹ for four rotors; for more, the pseudo-inverse W⁺ = Wᵀ(WWᵀ)⁻¹, which gives the
    σ² of least norm among those with W σ² = u (the allocation, where it is ≥ 0).

    The thrust u4 is the magnitude of the rotor force, which points along body −z.
    """
    squares = sp.symbols(f"s1:{len(sigma) + 1}")
    to_squares = {s**2: sq for s, sq in zip(sigma, squares)}
    inputs = sp.Matrix([torque[0], torque[1], torque[2], -force[2]]).xreplace(to_squares)
    W = inputs.jacobian(sp.Matrix(squares))
    if (inputs - W * sp.Matrix(squares)).expand() != sp.zeros(4, 1):
        raise ValueError("the rotor inputs are not linear in the squared rotor speeds")
    inverse = W.inv() if W.is_square else W.T * (W * W.T).inv()
    return W, inverse.applyfunc(sp.factor)


def rotor_speeds(W_inv: sp.Matrix) -> tuple[sp.Matrix, sp.Matrix]:
    """σ = √(W⁻¹u) (1.3): (the squares W⁻¹u, σ). Real only where every square is ≥ 0 — which is
    the feasibility condition every target checks (for more than four rotors, of W⁺u: where it
    fails, the runtime's allocation looks for another σ² ≥ 0, see `quadgen.allocation`)."""
    squares = W_inv * U
    return squares, squares.applyfunc(sp.sqrt)


def body_wrench_in_inputs(force: sp.Matrix, torque: sp.Matrix, W_inv: sp.Matrix,
                          sigma: tuple[sp.Symbol, ...]) -> tuple[sp.Matrix, sp.Matrix]:
    """f_rotors and τ in terms of u, by substituting σ² = W⁻¹u (1.3): "we write our equations of
    motion in terms of inputs" (any σ² with W σ² = u gives the same wrench, W⁺u among them)."""
    squares = W_inv * U
    by_square = {s**2: squares[i] for i, s in enumerate(sigma)}
    return force.xreplace(by_square).expand(), torque.xreplace(by_square).expand()


# --- 1.4 rotation and the Euler-rate map -----------------------------------------------------

def elementary_rotation(axis: int, angle: sp.Symbol) -> sp.Matrix:
    """Rotation by `angle` about coordinate axis 0 (x), 1 (y) or 2 (z), right-handed."""
    c, s = sp.cos(angle), sp.sin(angle)
    # (i, j) follows the axis cyclically, so that e.g. about y, z turns towards x.
    i, j = (axis + 1) % 3, (axis + 2) % 3
    R = sp.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def rotation() -> sp.Matrix:
    """R01 = Rz(θ1) Ry(θ2) Rx(θ3), mapping body vectors to the world frame (1.4)."""
    return elementary_rotation(2, theta1) * elementary_rotation(1, theta2) * elementary_rotation(0, theta3)


def euler_rate_map() -> tuple[sp.Matrix, sp.Expr, sp.Matrix]:
    """E(θ) with w = E θ̇, its determinant, and S = E⁻¹ with θ̇ = S w (1.4).

    w is the sum of the three Euler rates, each about its own axis, expressed in the body frame:
    θ̇1 about world z (seen through Rx(θ3)ᵀ Ry(θ2)ᵀ), θ̇2 about the intermediate y (through
    Rx(θ3)ᵀ), θ̇3 about body x. S exists only where det E ≠ 0, i.e. cos θ2 ≠ 0 (gimbal lock).
    """
    Rx, Ry = elementary_rotation(0, theta3), elementary_rotation(1, theta2)
    axes = sp.eye(3)
    E = sp.Matrix.hstack(Rx.T * Ry.T * axes[:, 2], Rx.T * axes[:, 1], axes[:, 0])
    det = sp.trigsimp(E.det())
    # trigsimp writes sin/cos as tan; the targets share one sin and one cos per angle.
    S = (E.adjugate() / det).applyfunc(sp.trigsimp).replace(sp.tan, lambda a: sp.sin(a) / sp.cos(a))
    return E, det, S


# --- 1.4 equations of motion -----------------------------------------------------------------

def world_force(R: sp.Matrix, force: sp.Matrix) -> sp.Matrix:
    """f = R01 f_rotors + m g e3 (1.4): the body force rotated into the world frame, then gravity
    added (world z points down)."""
    return (R * force + m * g * E3).applyfunc(sp.expand)


def newton_euler(f_world: sp.Matrix, S: sp.Matrix, torque: sp.Matrix) -> sp.Matrix:
    """The 12 equations ẋ = f(x, u, p) (1.4): q̇ = v, v̇ = f/m, θ̇ = S w, and
    J ẇ + ŵ J w = τ solved for ẇ."""
    w = X[9:12, 0]
    J = sp.diag(J1, J2, J3)
    w_dot = J.inv() * (torque - w.cross(J * w))
    v_dot = (f_world / m).applyfunc(sp.expand)
    return sp.Matrix.vstack(X[3:6, 0], v_dot, S * w, w_dot.applyfunc(sp.factor_terms))


def state_kinds() -> dict[str, str]:
    """What each state of x = (q, v, θ, w) is (1.4): θ1 is yaw, θ2 and θ3 roll and pitch."""
    kinds = {**dict.fromkeys((q1, q2, q3), "position"), **dict.fromkeys((v1, v2, v3), "velocity"),
             theta1: "yaw", theta2: "attitude", theta3: "attitude", **dict.fromkeys((w1, w2, w3), "angular rate")}
    return {str(state): kinds[state] for state in X}


# --- 1.5 linearization -----------------------------------------------------------------------

def hover_state() -> dict[sp.Symbol, sp.Expr]:
    """At rest and level (1.5): v = 0, w = 0, θ2 = θ3 = 0; position and yaw stay free."""
    return {v1: 0, v2: 0, v3: 0, theta2: 0, theta3: 0, w1: 0, w2: 0, w3: 0}


def hover_equilibrium(f: sp.Matrix, W_inv: sp.Matrix, sigma: tuple[sp.Symbol, ...]) -> tuple[dict, dict]:
    """The hover input, solved from f(x*, u) = 0 on the branch with positive thrust, and the
    rotor speeds that produce it (positive roots of σ² = W⁻¹u*)."""
    u_star = solve_equilibrium(f, hover_state(), tuple(U), admissible=lambda s: s[u4].is_positive)
    squares = W_inv * U.xreplace(u_star)
    sigma_star = {}
    for s, square in zip(sigma, squares):
        roots = [r for r in sp.solve(s**2 - square, s) if r.is_nonnegative]
        if len(roots) != 1:
            raise ValueError(f"hover speed of {s} is not unique: {roots}")
        sigma_star[s] = roots[0]
    return u_star, sigma_star


# --- the model -------------------------------------------------------------------------------

def derive(airframe: Airframe | None = None) -> Model:
    """Run every step for `airframe` (the notes' `plus` by default) and hand the results to the
    toolchain as one `Model`, named after the airframe. A step that cannot be carried out raises
    `DerivationFailed` with the results of the steps before it, so that the check still compares
    those with the notes."""
    airframe = airframe or airframes.builtin("plus")
    sigma = rotor_speed_symbols(airframe)
    rotor_speeds_group = tuple(Variable(s, "rad/s", f"speed of rotor {i}" + (f" ({r.label})" if r.label else ""))
                               for i, (s, r) in enumerate(zip(sigma, airframe.rotors), 1))
    groups = {"x": STATES, "u": INPUTS, "p": PARAMS, "sigma": rotor_speeds_group}
    steps = Steps(groups, airframe)
    record = steps.record
    with steps("rotor_forces", "1.2"):
        force_sigma, torque_sigma = rotor_forces(airframe)
        record("tau_x", torque_sigma[0], "torque about body x")
        record("tau_y", torque_sigma[1], "torque about body y")
        record("tau_z", torque_sigma[2], "torque about body z")
        record("thrust", -force_sigma[2], "total thrust (magnitude, along body −z)")
        record("f_rotors_sigma", force_sigma, "rotor force in the body frame")
    with steps("mixer", "1.3"):
        W, W_inv = mixer(force_sigma, torque_sigma, sigma)
        record("W", W, "the mixer W, u = W σ²")
        record("W_inv", W_inv, "its inverse, σ² = W⁻¹ u" if W.is_square else "its pseudo-inverse W⁺ = Wᵀ(WWᵀ)⁻¹, σ² = W⁺ u")
    with steps("rotor_speeds", "1.3"):
        squares, speeds = rotor_speeds(W_inv)
        record("rotor_speeds", speeds, "rotor speeds σ = √(W⁻¹u), real where every W⁻¹u ≥ 0")
    with steps("rotation", "1.4"):
        R = rotation()
        record("R01", R, "rotation body → world, Rz(θ1) Ry(θ2) Rx(θ3)")
    with steps("euler_rate_map", "1.4"):
        E, det_E, S = euler_rate_map()
        record("E", E, "Euler-rate kinematics, w = E(θ) θ̇")
        record("det_E", det_E, "det E: S is singular where cos θ2 = 0")
        record("S", S, "Euler-rate map, θ̇ = S(θ) w")
    with steps("body_wrench_in_inputs", "1.4"):
        force, torque = body_wrench_in_inputs(force_sigma, torque_sigma, W_inv, sigma)
        record("f_rotors", force, "rotor force in the body frame, in inputs")
        record("tau", torque, "body torque, in inputs")
    with steps("world_force", "1.4"):
        f_world = world_force(R, force)
        record("f_world", f_world, "total force in the world frame, R01 f_rotors + m g e3")
    with steps("newton_euler", "1.4"):
        f = newton_euler(f_world, S, torque)
        record("f", f, "the 12 equations of motion ẋ = f(x, u, p)")
    with steps("hover_equilibrium", "1.5"):
        u_star, sigma_star = hover_equilibrium(f, W_inv, sigma)
        record("hover_input", U.xreplace(u_star), "hover input, from f(x*, u) = 0")
        record("hover_rotor_speeds", sp.Matrix(list(sigma_star.values())), "hover rotor speeds")
    with steps("jacobians", "1.5"):
        A, B = jacobians(f, X, U)
        at_hover = {**hover_state(), **u_star}
        A_hover_yaw, B_hover_yaw = A.xreplace(at_hover), B.xreplace(at_hover)
        A_hover, B_hover = A_hover_yaw.xreplace({theta1: 0}), B_hover_yaw.xreplace({theta1: 0})
        dx = sp.Matrix([deviation(s) for s in X])
        du = sp.Matrix([deviation(s) for s in U])
        record("A_hover_yaw", A_hover_yaw, "A at hover, any yaw θ1")
        record("A_hover", A_hover, "A at hover, θ1 = 0")
        record("B_hover", B_hover, "B at hover")
        record("linear", A_hover * dx + B_hover * du, "the 12 linear equations δẋ = A δx + B δu")

    sigma_squared = sp.Matrix([s**2 for s in sigma])
    inverse = "W⁻¹" if W.is_square else "W⁺"
    functions = (
        Function("f", ("x", "u", "p"), f, "state derivative ẋ = f(x, u, p), notes 1.4", "xdot"),
        Function("A", ("x", "u", "p"), A, "A = ∂f/∂x at (x, u, p), notes 1.5", "A"),
        Function("B", ("x", "u", "p"), B, "B = ∂f/∂u at (x, u, p), notes 1.5", "B"),
        Function("inputs_from_rotor_speeds", ("sigma", "p"), W * sigma_squared, "u = W σ², notes 1.3", "u"),
        Function("rotor_speed_squares_from_inputs", ("u", "p"), squares, f"σ² = {inverse} u, notes 1.3",
                 "sigma_squared"),
        Function("rotor_speeds_from_inputs", ("u", "p"), speeds, f"σ = √({inverse} u), notes 1.3", "sigma",
                 domain=tuple(squares)),
        Function("hover_input", ("p",), U.xreplace(u_star), "u* holding hover, notes 1.5", "u"),
        Function("regularity", ("x",), sp.Matrix([-det_E]),
                 "cos θ2 = −det E: the Euler-rate map S is singular where it vanishes (gimbal lock), notes 1.4",
                 "cos_theta2"),
        Function("rotation", ("x",), R, "R01 = Rz(θ1) Ry(θ2) Rx(θ3), body vectors to the world frame, notes 1.4", "R01"),
    )
    return Model(
        name=airframe.name,
        source="derivation.quadrotor:derive",
        groups=groups,
        functions=functions,
        results=steps.results,
        description=conventions(airframe),
        airframe=airframe,
        guarded=("f", "A", "B"),
        # θ1, yaw, turns all the way round; roll and pitch stay within ±90° (gimbal lock, 1.4).
        wrapped=("theta1",),
        # What a flight's metrics measure: where the vehicle is, and how it is turned.
        position=("q1", "q2", "q3"),
        attitude=("theta1", "theta2", "theta3"),
        kinds=state_kinds(),
        # Hover holds at any position and yaw: the states hover_state leaves free.
        free=tuple(str(s) for s in X if s not in hover_state()),
        regularity="regularity",
        # Within 1e-6 rad of θ2 = ±90° S(θ) is ~1e6 times its size at hover: refuse, or stop there.
        min_regularity=1e-6,
        rounding=1e-12,
    )
