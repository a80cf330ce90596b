"""A linear state-feedback controller about a reference: u = u_ref − K (x − x_ref), the yaw
error wrapped, so that a vehicle at yaw 3.1 rad told to hold −3.1 rad turns 0.08 rad, not 6.2."""

from __future__ import annotations

import dataclasses

import numpy as np

from quadgen import integration
from quadgen.backends import DEFAULT_MODEL, metadata

def wrapped_angle(angle):
    """`angle` into (−π, π]: angle − 2π ⌈(angle − π) / 2π⌉ (quadgen.integration's, the C closed
    loop's formula too)."""
    return integration.wrapped_angle(angle, np.ceil)


def wrapped_error(x, x_ref, yaw: int):
    """x − x_ref with entry `yaw` wrapped into (−π, π]."""
    error = np.asarray(x, dtype=np.float64) - x_ref
    error[..., yaw] = wrapped_angle(error[..., yaw])
    return error


def _frozen(value, name: str, shape: tuple[int, ...]) -> np.ndarray:
    array = np.array(value, dtype=np.float64)
    if array.shape[-len(shape):] != shape or array.ndim not in (len(shape), len(shape) + 1):
        expected = f"{shape} or (N, {', '.join(map(str, shape))})"
        raise ValueError(f"LinearController: {name} must have shape {expected}, got {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"LinearController: {name} has a value that is not finite")
    array.flags.writeable = False
    return array


@dataclasses.dataclass(frozen=True, eq=False)
class LinearController:
    """u(x) = u_ref − K (x − x_ref), the yaw error wrapped into (−π, π].

    K: (4, 12) gains (or (N, 4, 12), one per vehicle); x_ref: (12,) the state held (or (N, 12));
    u_ref: (4,) the input that holds it (or (N, 4)); yaw: the index in x of the state whose error
    is wrapped, the model's (its metadata's WRAPPED, θ1) unless given. What `lqr`
    designed it from, where it did: model (its name), dt (None: continuous), Q, R, P (the Riccati
    solution) and the closed loop's eigenvalues (of A − BK, or Ad − Bd K).
    """

    K: np.ndarray
    x_ref: np.ndarray
    u_ref: np.ndarray
    yaw: int | None = None
    model: str = ""
    dt: float | None = None
    Q: np.ndarray | None = None
    R: np.ndarray | None = None
    P: np.ndarray | None = None
    eigenvalues: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.yaw is None:
            meta = metadata(self.model or DEFAULT_MODEL)
            object.__setattr__(self, "yaw", meta.NAMES["x"].index(meta.WRAPPED[0]))
        names = metadata(self.model or DEFAULT_MODEL).NAMES
        states, inputs = len(names["x"]), len(names["u"])
        object.__setattr__(self, "K", _frozen(self.K, "K", (inputs, states)))
        object.__setattr__(self, "x_ref", _frozen(self.x_ref, "x_ref", (states,)))
        object.__setattr__(self, "u_ref", _frozen(self.u_ref, "u_ref", (inputs,)))
        counts = {a.shape[0] for a, rank in ((self.K, 3), (self.x_ref, 2), (self.u_ref, 2)) if a.ndim == rank}
        if len(counts) > 1:
            raise ValueError(f"LinearController: K, x_ref and u_ref are for different numbers of vehicles: {sorted(counts)}")

    @property
    def vehicles(self) -> int | None:
        """How many vehicles it holds gains for (None: one controller for any number)."""
        for array, rank in ((self.K, 3), (self.x_ref, 2), (self.u_ref, 2)):
            if array.ndim == rank:
                return array.shape[0]
        return None

    def u(self, x, x_ref=None):
        """The command at x (12,) or (N, 12), about x_ref (the controller's by default)."""
        error = wrapped_error(x, self.x_ref if x_ref is None else x_ref, self.yaw)
        return self.u_ref - np.einsum("...ij,...j->...i", self.K, error)

    __call__ = u

    def with_reference(self, x_ref) -> "LinearController":
        """The same gains about another reference (e.g. a new setpoint's position and yaw)."""
        return dataclasses.replace(self, x_ref=x_ref)

    @classmethod
    def stack(cls, controllers) -> "LinearController":
        """One controller per vehicle, from a sequence of single ones."""
        controllers = list(controllers)
        if not controllers or any(c.vehicles is not None for c in controllers):
            raise ValueError("LinearController.stack: expected a non-empty sequence of single controllers")
        yaws = {c.yaw for c in controllers}
        if len(yaws) > 1:
            raise ValueError("LinearController.stack: the controllers index yaw differently")
        return cls(np.stack([c.K for c in controllers]), np.stack([c.x_ref for c in controllers]),
                   np.stack([c.u_ref for c in controllers]), yaws.pop(), controllers[0].model)
