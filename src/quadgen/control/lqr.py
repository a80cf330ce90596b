"""LQR about hover: the gains K minimizing ∫ δxᵀQδx + δuᵀRδu dt (continuous, dt=None) or
Σ δx_kᵀQδx_k + δu_kᵀRδu_k (discrete, on the zero-order hold of the linearization at steps of dt),
for the model linearized at a hover state (notes 1.5: A and B at (x*, u*))."""

from __future__ import annotations

import numpy as np

from quadgen.control.checks import largest_entry, unobservable_modes
from quadgen.control.discrete import discretize, positive_dt
from quadgen.control.linear import LinearController
from quadgen.control.scipy_needed import linalg
from quadgen.control.weights import bryson, kind

# A Riccati solution whose residual ‖ARE(P)‖ exceeds this fraction of ‖Q‖ is not one.
RESIDUAL = 1e-6


def lqr(model, p, Q=None, R=None, dt=None, x_ref=None) -> LinearController:
    """The LQR controller holding x_ref (a hover state: position and yaw; the origin facing θ1 = 0
    by default) with u_ref = the hover input, for `model` (`quadgen.load()`) with parameters p.

    Q (n_x × n_x) ⪰ 0 and R (n_u × n_u) ≻ 0, symmetric; by default Bryson's rule from
    `quadgen.control.Tolerances()` (`quadgen.control.bryson`). dt=None: continuous LQR (the CARE);
    dt given: discrete LQR on the zero-order hold (Ad, Bd) (the DARE). Before solving, the problem
    is checked and what fails is named: R ≻ 0, Q ⪰ 0, (A, B) stabilizable, (A, Q) detectable."""
    scipy_linalg = linalg("lqr")
    names = model.state_names
    x_ref = _hover_state(x_ref, names, model.metadata.FREE)
    u_ref = np.asarray(model.hover_input(p), dtype=np.float64)
    default_Q, default_R = bryson(model, p) if Q is None or R is None else (None, None)
    Q = _weights("Q", default_Q if Q is None else Q, len(names), semidefinite=True)
    R = _weights("R", default_R if R is None else R, len(u_ref), semidefinite=False)
    if dt is None:
        A, B = model.linearize(x_ref, u_ref, p)
    else:
        dt = positive_dt(dt)
        A, B, _ = discretize(model, x_ref, u_ref, dt, p)
    discrete = dt is not None
    _check_stabilizable(model, A, B, discrete)
    _check_detectable(model, A, Q, discrete)
    if discrete:
        P = scipy_linalg.solve_discrete_are(A, B, Q, R)
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    else:
        P = scipy_linalg.solve_continuous_are(A, B, Q, R)
        K = np.linalg.solve(R, B.T @ P)
    residual = riccati_residual(A, B, Q, R, P, discrete)
    if not residual <= RESIDUAL * np.linalg.norm(Q):
        raise ArithmeticError(f"lqr: the Riccati solver's P leaves a residual of {residual:.3g} (‖Q‖ = "
                              f"{np.linalg.norm(Q):.3g}); the problem is too badly scaled to solve in float64")
    eigenvalues = np.linalg.eigvals(A - B @ K)
    stable = np.abs(eigenvalues).max() < 1 if discrete else eigenvalues.real.max() < 0
    if not stable:
        raise ArithmeticError("lqr: the gains found do not stabilize the linearization (eigenvalues of the closed "
                              f"loop {np.sort_complex(eigenvalues)})")
    return LinearController(K, x_ref, u_ref, None, model.model_name, dt, Q, R, P, eigenvalues)


def riccati_residual(A, B, Q, R, P, discrete: bool) -> float:
    """‖ARE(P)‖ (Frobenius): AᵀP + PA − PBR⁻¹BᵀP + Q, or AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q."""
    if discrete:
        gain = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        equation = A.T @ P @ A - P - A.T @ P @ B @ gain + Q
    else:
        equation = A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T @ P) + Q
    return float(np.linalg.norm(equation))


def _hover_state(x_ref, names, free) -> np.ndarray:
    """x_ref checked: a state of the model's, nonzero only where hover leaves it free (`free`)."""
    if x_ref is None:
        return np.zeros(len(names))
    state = np.array(x_ref, dtype=np.float64)
    if state.shape != (len(names),):
        raise ValueError(f"lqr: x_ref must have shape ({len(names)},), got {state.shape}")
    if not np.isfinite(state).all():
        raise ValueError(f"lqr: x_ref: {names[int(np.argmin(np.isfinite(state)))]} is not finite")
    moving = [name for name, value in zip(names, state) if value != 0 and name not in free]
    if moving:
        raise ValueError(f"lqr: x_ref must be a hover state (only {', '.join(free)} nonzero), but "
                         f"{moving[0]} = {float(state[names.index(moving[0])])!r}")
    return state


def _weights(name: str, value, size: int, semidefinite: bool) -> np.ndarray:
    matrix = np.array(value, dtype=np.float64)
    if matrix.shape != (size, size):
        raise ValueError(f"lqr: {name} must have shape ({size}, {size}), got {matrix.shape}")
    if not np.isfinite(matrix).all():
        raise ValueError(f"lqr: {name} has a value that is not finite")
    scale = np.abs(matrix).max()
    if np.abs(matrix - matrix.T).max() > 1e-12 * scale:
        raise ValueError(f"lqr: {name} must be symmetric")
    smallest = np.linalg.eigvalsh(matrix).min() if size else 0.0
    if semidefinite and smallest < -1e-12 * scale:
        raise ValueError(f"lqr: {name} must be positive semidefinite, but it has the eigenvalue {smallest:.6g}")
    if not semidefinite and not smallest > 1e-14 * scale:
        raise ValueError(f"lqr: {name} must be positive definite (every input weighted), but its smallest "
                         f"eigenvalue is {smallest:.6g}")
    return matrix


def _check_stabilizable(model, A, B, discrete: bool) -> None:
    for value, vector in unobservable_modes(A.T, B.T, discrete):
        state = model.state_names[largest_entry(vector)]
        raise ValueError(f"lqr: (A, B) is not stabilizable: no input moves {state} ({kind(model, state)}) at x_ref, "
                         f"directly or through the dynamics, and its mode does not decay by itself "
                         f"(eigenvalue {_shown(value)}); check the parameters (e.g. g = 0 leaves no way to move "
                         "sideways)")


def _check_detectable(model, A, Q, discrete: bool) -> None:
    for value, vector in unobservable_modes(A, Q, discrete):
        state = model.state_names[largest_entry(vector)]
        raise ValueError(f"lqr: no weight on {kind(model, state)}: {state} is not detectable (Q reaches it neither "
                         f"directly nor through the dynamics, and its mode, eigenvalue {_shown(value)}, does not "
                         f"decay by itself); give {state} a weight in Q")


def _shown(value: complex) -> str:
    return f"{value.real:.3g}" if abs(value.imag) < 1e-12 else f"{value:.3g}"
