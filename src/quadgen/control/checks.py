"""Whether an LQR problem has a solution: the modes the inputs cannot move must decay by
themselves (stabilizability of (A, B)), and so must the modes the weights cannot see
(detectability of (A, Q)). Both are one test on the dual pair: the unobservable subspace of
(A, C), the kernel of [C; CA; …; CAⁿ⁻¹], on which A's eigenvalues must be stable.
"""

from __future__ import annotations

import numpy as np

# A singular value below this fraction of the largest of its (scaled) observability matrix is zero.
RANK_TOLERANCE = 1e-9
# An eigenvalue this near the stability boundary (relative to ‖A‖) is on it: a mode that does not decay.
BOUNDARY = 1e-9


def unobservable_modes(A: np.ndarray, C: np.ndarray, discrete: bool) -> list[tuple[complex, np.ndarray]]:
    """The modes of A that C cannot see and that do not decay: (eigenvalue, eigenvector) pairs,
    each vector in the coordinates of x. `discrete`: decay is |λ| < 1, else Re λ < 0."""
    n = A.shape[0]
    blocks, block = [], C
    for _ in range(n):
        size = np.linalg.norm(block)
        if size > 0:
            blocks.append(block / size)  # scaling a block's rows keeps its kernel
        block = block @ A
    if not blocks:
        unseen = np.eye(n)
    else:
        _, singular, rows = np.linalg.svd(np.vstack(blocks))
        rank = int((singular > RANK_TOLERANCE * singular[0]).sum())
        unseen = rows[rank:].T
    if unseen.shape[1] == 0:
        return []
    values, vectors = np.linalg.eig(unseen.T @ A @ unseen)  # A on its invariant subspace
    margin = BOUNDARY * max(1.0, np.linalg.norm(A, 2))
    lasting = np.abs(values) >= 1.0 - margin if discrete else values.real >= -margin
    return [(complex(values[i]), unseen @ vectors[:, i]) for i in np.flatnonzero(lasting)]


def largest_entry(vector: np.ndarray) -> int:
    return int(np.argmax(np.abs(vector)))
