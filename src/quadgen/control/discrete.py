"""The exact zero-order-hold discretization of the model's linearization at a point.

About (x, u), with u held over each step of length dt, the model is ẋ ≈ f(x, u) + A δx + B δu
(notes 1.5, without assuming an equilibrium). Its exact solution after dt is

    δx⁺ = Ad δx + Bd δu + c,   Ad = e^{A dt},  Bd = ∫₀^dt e^{Aτ} dτ B,  c = ∫₀^dt e^{Aτ} dτ f(x, u),

all three read off one matrix exponential of the augmented matrix [[A, B, f], [0, 0, 0]] dt
(Van Loan). At an equilibrium f = 0 and so c = 0.
"""

from __future__ import annotations

import numpy as np

from quadgen.arrays import as_dt
from quadgen.control.scipy_needed import linalg


def positive_dt(value) -> float:
    dt = as_dt(value)
    if not dt > 0:
        raise ValueError(f"dt: must be > 0, got {value!r}")
    return dt


def discretize(model, x, u, dt, p):
    """(Ad, Bd, c) at (x, u, p) for steps of dt; batched like A and B: (12, 12), (12, 4), (12,)
    for one point, with a leading N for a batch. `model` is any `quadgen.load()` model."""
    expm = linalg("discretize").expm
    dt = positive_dt(dt)
    A, B = model.linearize(x, u, p)
    xdot = model.f(x, u, p)
    n, m = A.shape[-1], B.shape[-1]
    augmented = np.zeros((*A.shape[:-2], n + m + 1, n + m + 1))
    augmented[..., :n, :n] = A * dt
    augmented[..., :n, n:n + m] = B * dt
    augmented[..., :n, n + m] = xdot * dt
    exponential = expm(augmented)
    return exponential[..., :n, :n], exponential[..., :n, n:n + m], exponential[..., :n, n + m]
