"""Control allocation of a multirotor with n ≥ 4 rotors: the minimum-norm non-negative squared rotor
speeds that produce a command, and the nearest command that some non-negative speeds produce.

A command u = (τx, τy, τz, T) is produced by squared speeds s = σ² ≥ 0 through u = W s with
W = D W0, D = diag(l k_f, l k_f, k_m, k_f) and W0 (4, n) geometry only (rows −yᵢ, xᵢ, −spinᵢ, 1,
positions in units of l). This module works in the normalized command v = D⁻¹u, so W0 s = v, and
takes W0 alone: the per-point parameters stay with the caller (u → v before, v → u after).

The norms, and why:

- `squares`: among all s ≥ 0 with W0 s = v, the one of least Euclidean norm ‖s‖₂. k_f s is the
  vector of rotor thrusts, so this is the allocation whose rotor thrusts have the least sum of
  squares: the load spread as evenly as the command allows. Where the pseudo-inverse W0⁺v is
  non-negative it is that (the classic mixer); elsewhere a small convex QP, solved exactly.
- `nearest`: the feasible command v' nearest to v in the Euclidean norm of v. In physical units
  ‖D⁻¹(u − u')‖ k_f = ‖(Δτx / l, Δτy / l, Δτz k_f / k_m, ΔT)‖: roll and pitch torque divided by
  the arm, yaw torque times k_f / k_m, and thrust, each in newtons of rotor thrust (the thrust
  difference that would produce it), so no component's units dominate the comparison.

Both are exact finite computations (no iteration, no SciPy): an enumeration of the supports the
optimum can have, precomputed once per W0 and evaluated for a whole batch with matrix products.
Needs NumPy alone.
"""

from __future__ import annotations

from itertools import combinations
from numbers import Integral, Real

import numpy as np

MIN_ROTORS, MAX_ROTORS = 4, 12
# A column subset whose smallest singular value is at most this times W0's largest counts as
# rank-deficient: its pseudo-inverse would amplify rounding by more than 1e9.
RANK_RTOL = 1e-9
# A candidate s = P v counts as non-negative when every entry is ≥ −RTOL ‖P‖₂ ‖v‖₂: its entries'
# rounding error is a few ε ‖P‖₂ ‖v‖₂, so this is ~1e3 times that, and relative to the size of v
# (v = 0 gives s = 0 exactly, a boundary point with an exact 0 entry is accepted).
RTOL = 1e-12
# The candidate array of one chunk of points is kept to about this many bytes: a chunk that stays
# in a core's L2 cache ran 3 to 10 times faster than chunks of 8 to 64 MB (measured, n = 6 to 12).
CHUNK_BYTES = 2**20


class Allocation:
    """Allocation for one geometry W0 (4, n), 4 ≤ n ≤ 12, of rank 4; precomputes every candidate.

    `squares(v)` → (s, feasible), `nearest(v)` → (v_feasible, s); v is (4,) or (..., 4).

    Why enumerating supports is exact:

    squares (min ‖s‖² s.t. W0 s = v, s ≥ 0, strictly convex): let s* be the optimum and F* its
    support. s* lies in the relative interior of the face {s ≥ 0, sᵢ = 0 for i ∉ F*}, so it is
    optimal (a local, hence global, minimum of a convex function) on the affine set
    {W0[:, F*] s_F = v}: s* is that set's minimum-norm point, pinv(W0[:, F*]) v. If W0[:, F*] has
    rank r < 4 (v = 0, v on a face of the cone), add 4 − r columns independent modulo its span,
    giving a rank-4 F: v lies in that span, so every solution on F has the added entries 0, the
    affine set on F is the one on F* and pinv(W0[:, F]) v = s* as well. Hence s* is among the
    candidates of the rank-4 subsets. Every candidate that is ≥ 0 (all of them reproduce W0 s = v: W0[:, F] has
    rank 4, checked at construction) is a feasible point, so none has a smaller norm than s*: the
    feasible candidate of least norm is s*. No feasible candidate ⇔ no s ≥ 0 reproduces v.

    nearest (min ‖W0 s − v‖ s.t. s ≥ 0): the projection v' = W0 s of v onto the cone {W0 s : s ≥ 0}
    is unique, and by Carathéodory some optimal s has a support F of linearly independent
    columns; on F it is the (unique) least-squares solution pinv(W0[:, F]) v. So the candidates
    of the independent subsets (size ≤ 4, and the empty one, s = 0) suffice; each non-negative
    one is a feasible point, and the one of least residual is optimal. The allocation returned is
    then `squares(v')`, the minimum-norm s among all optimal ones.

    Tolerances (relative to ‖v‖, so exact zeros and the apex v = 0 behave): a candidate P v is
    accepted when every entry is ≥ −rtol ‖P‖₂ ‖v‖₂; accepted outputs have such tiny negatives set
    to 0. Subsets within RANK_RTOL (relative to ‖W0‖₂) of rank-deficient count as rank-deficient.

    Fast path: where W0⁺v ≥ −rtol ‖W0⁺‖₂ ‖v‖₂ that is the answer (the minimum-norm solution of
    W0 s = v, and feasible); only the other points are searched. For n = 4 (W0 square, W0⁺ = W0⁻¹,
    s = W0⁻¹ v the only solution) there is only the fast path.

    chunk_bytes bounds the candidate array of one chunk of points (memory stays bounded for any N).
    """

    def __init__(self, W0, *, rtol: float = RTOL, chunk_bytes: int = CHUNK_BYTES):
        W0 = _geometry(W0)
        if isinstance(rtol, bool) or not isinstance(rtol, Real) or not 0 <= rtol < 1:
            raise ValueError(f"rtol must be a number in [0, 1), got {rtol!r}")
        if isinstance(chunk_bytes, bool) or not isinstance(chunk_bytes, Integral) or chunk_bytes <= 0:
            raise ValueError(f"chunk_bytes must be a positive integer, got {chunk_bytes!r}")
        n = W0.shape[1]
        self.n, self.rtol, self.chunk_bytes = n, float(rtol), int(chunk_bytes)
        self.W0 = _read_only(W0)
        sigma_max = np.linalg.norm(W0, 2)
        cutoff = RANK_RTOL * sigma_max
        # W0⁺ (n, 4); for a square W0 its inverse.
        pinv = np.linalg.inv(W0) if n == 4 else np.linalg.pinv(W0)
        self.pinv = _read_only(pinv)
        self._pinv_norm = np.linalg.norm(pinv, 2)

        # squares: the rank-4 subsets other than the full set (that one is the fast path).
        rank4, norms4 = [], []
        # nearest: the subsets of linearly independent columns, the empty one included.
        indep, normsi = [np.zeros((n, 4))], [0.0]
        for k in range(1, n + 1):
            subsets = np.array(list(combinations(range(n), k)))
            A = W0[:, subsets].transpose(1, 0, 2)                  # (m, 4, k)
            U, S, Vt = np.linalg.svd(A, full_matrices=False)       # S (m, min(4, k))
            # k ≤ 4: independent columns; k ≥ 4: rank 4 (both at k = 4).
            keep = (S > cutoff).all(axis=1)
            if not keep.any():
                continue
            U, S, Vt, subsets = U[keep], S[keep], Vt[keep], subsets[keep]
            P_sub = np.einsum("mji,mj,mkj->mik", Vt, 1.0 / S, U)  # pinv(W0[:, F]) (m, k, 4)
            P = np.zeros((len(subsets), n, 4))
            P[np.arange(len(subsets))[:, None], subsets, :] = P_sub
            norm = 1.0 / S.min(axis=1)                             # ‖pinv(W0[:, F])‖₂
            if k <= 4:
                indep.extend(P)
                normsi.extend(norm)
            if 4 <= k < n:
                rank4.extend(P)
                norms4.extend(norm)
        self._P4 = np.array(rank4).reshape(-1, n, 4)
        self._P4_norm = np.array(norms4)
        # Every rank-4 candidate reproduces v (W0 P_F = I to rounding), so squares need not check.
        off = np.abs(np.einsum("ij,kjl->kil", W0, self._P4) - np.eye(4)).max(initial=0.0)
        if off > 1e-6:
            raise RuntimeError(f"a rank-4 subset's pseudo-inverse does not reproduce v ({off:.1e}): a bug")
        self._Pi = np.array(indep)
        self._Pi_norm = np.array(normsi)
        # Least-squares residual of each independent candidate: v − W0 P_F v = R_F v.
        self._Ri = np.eye(4) - np.einsum("ij,kjl->kil", W0, self._Pi)
        # The candidates of a batch are v @ flat: (points, entry, candidate) after a reshape.
        self._P4_flat, self._Pi_flat, self._Ri_flat = (
            np.ascontiguousarray(P.transpose(2, 1, 0).reshape(4, -1)) for P in (self._P4, self._Pi, self._Ri))

    @property
    def candidate_counts(self) -> tuple[int, int]:
        """(rank-4 subsets searched by squares besides the full one, independent subsets of nearest)."""
        return len(self._P4), len(self._Pi)

    def squares(self, v):
        """(s, feasible): s (..., n) the minimum-norm s ≥ 0 with W0 s = v where one exists
        (`feasible` (...,) True), else W0⁺v (some entries negative: by how much says how far).
        For v of shape (4,), s is (n,) and feasible a 0-d bool array."""
        v, shape = _commands(v)
        s, feasible = self._squares(v)
        return s.reshape(shape + (self.n,)), feasible.reshape(shape)

    def nearest(self, v):
        """(v_feasible, s): the feasible command nearest to v (Euclidean norm of v; v itself where v
        is feasible) and its minimum-norm allocation s ≥ 0 (the s of `squares`)."""
        v, shape = _commands(v)
        s, feasible = self._squares(v)
        v_feasible = v.copy()
        out = ~feasible
        if out.any():
            s_nn = self._nnls(v[out])
            v_proj = s_nn @ self.W0.T
            s_min, ok = self._squares(v_proj)
            # v_proj is W0 s_nn with s_nn ≥ 0: feasible but for rounding; keep s_nn if it is not.
            s_min[~ok] = s_nn[~ok]
            s[out], v_feasible[out] = s_min, v_proj
        return v_feasible.reshape(shape + (4,)), s.reshape(shape + (self.n,))

    def _squares(self, v):
        s = v @ self.pinv.T
        size = np.linalg.norm(v, axis=1)
        feasible = s.min(axis=1, initial=0.0) >= -self.rtol * self._pinv_norm * size
        search = np.flatnonzero(~feasible)
        K = len(self._P4)
        if len(search) and K:
            for rows in _chunks(search, K * self.n * 8, self.chunk_bytes):
                # (points, entry, candidate): reductions over the entry run over contiguous rows.
                cand = (v[rows] @ self._P4_flat).reshape(len(rows), self.n, K)
                tol = self.rtol * size[rows, None] * self._P4_norm
                norm2 = np.einsum("pik,pik->pk", cand, cand)
                norm2[cand.min(axis=1) < -tol] = np.inf
                best = norm2.argmin(axis=1)
                found = np.flatnonzero(np.isfinite(norm2[np.arange(len(rows)), best]))
                s[rows[found]] = cand[found, :, best[found]]
                feasible[rows[found]] = True
        np.maximum(s, 0.0, out=s, where=feasible[:, None])
        return s, feasible

    def _nnls(self, v):
        """An optimal s ≥ 0 of min ‖W0 s − v‖ per point (not necessarily of least norm)."""
        K = len(self._Pi)
        s = np.empty((len(v), self.n))
        size = np.linalg.norm(v, axis=1)
        for rows in _chunks(np.arange(len(v)), K * (self.n + 4) * 8, self.chunk_bytes):
            cand = (v[rows] @ self._Pi_flat).reshape(len(rows), self.n, K)
            res = (v[rows] @ self._Ri_flat).reshape(len(rows), 4, K)
            res2 = np.einsum("pik,pik->pk", res, res)
            tol = self.rtol * size[rows, None] * self._Pi_norm
            res2[cand.min(axis=1) < -tol] = np.inf                # the empty set always stays
            best = res2.argmin(axis=1)
            s[rows] = cand[np.arange(len(rows)), :, best]
        return np.maximum(s, 0.0)


def _geometry(W0) -> np.ndarray:
    W0 = np.asarray(W0)
    if W0.dtype.kind not in "iuf":
        raise ValueError(f"W0 must be an array of real numbers, got dtype {W0.dtype}")
    W0 = W0.astype(np.float64)
    if W0.ndim != 2 or W0.shape[0] != 4:
        raise ValueError(f"W0 must be a 2-D array of shape (4, n), got shape {W0.shape}")
    n = W0.shape[1]
    if not MIN_ROTORS <= n <= MAX_ROTORS:
        raise ValueError(f"W0 must have {MIN_ROTORS} to {MAX_ROTORS} columns (rotors), got {n}")
    if not np.isfinite(W0).all():
        i, j = np.argwhere(~np.isfinite(W0))[0]
        raise ValueError(f"W0 must be finite, got {W0[i, j]} at row {i}, column {j}")
    S = np.linalg.svd(W0, compute_uv=False)
    rank = int((S > RANK_RTOL * S[0]).sum())
    if rank < 4:
        raise ValueError(f"W0 must have rank 4 (the rotors must produce every torque and thrust), "
                         f"got rank {rank}")
    return W0


def _commands(v):
    """v as (N, 4) float64 and its leading shape; ValueError naming the shape or the first
    non-finite point."""
    v = np.asarray(v)
    if v.dtype.kind not in "iuf":
        raise ValueError(f"v must be an array of real numbers, got dtype {v.dtype}")
    if v.ndim == 0 or v.shape[-1] != 4:
        raise ValueError(f"v must have shape (4,) or (..., 4) (τx, τy, τz, T normalized), got shape {v.shape}")
    shape = v.shape[:-1]
    flat = v.reshape(-1, 4).astype(np.float64)
    bad = ~np.isfinite(flat).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        at = np.unravel_index(first, shape)
        where = "" if not shape else f" at point {int(at[0]) if len(shape) == 1 else tuple(int(i) for i in at)}"
        raise ValueError(f"v must be finite, got {flat[first].tolist()}{where}")
    return flat, shape


def _chunks(rows, bytes_per_row, chunk_bytes):
    step = max(1, chunk_bytes // bytes_per_row)
    for start in range(0, len(rows), step):
        yield rows[start:start + step]


def _read_only(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=np.float64)
    array.flags.writeable = False
    return array
