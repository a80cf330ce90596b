"""Control allocation (quadgen.allocation) against references built here: SciPy's NNLS, the
minimum-norm QP as a least-distance program solved by Lawson–Hanson through NNLS, the KKT
conditions of both problems, and the square W0's inverse; on plus, x, hexa and octo geometries.

SciPy's nnls (1.15 on) sometimes returns a point that is not optimal with a false rnorm of 0
(scipy/scipy#25389; it happens here on near-degenerate LDPs), so every NNLS answer used as a
reference is checked against the KKT conditions first, and SciPy's BVLS (lsq_linear) takes over
where nnls fails them."""

from itertools import combinations

import numpy as np
import pytest
from scipy.optimize import linprog, lsq_linear, nnls

from quadgen.allocation import Allocation


def geometry(positions, spins):
    """W0 (4, n): rows −yᵢ, xᵢ, −spinᵢ, 1 (positions in units of l)."""
    p = np.asarray(positions, dtype=float)
    return np.vstack([-p[:, 1], p[:, 0], -np.asarray(spins, dtype=float), np.ones(len(p))])


def ring(degrees, spins):
    a = np.radians(degrees)
    return geometry(np.c_[np.cos(a), np.sin(a)], spins)


PLUS = geometry([(1, 0), (0, 1), (-1, 0), (0, -1)], [1, -1, 1, -1])
X = ring([45, 135, 225, 315], [-1, 1, -1, 1])
HEXA = ring([-30, -90, -150, 150, 90, 30], [-1, 1, -1, 1, -1, 1])
OCTO = ring(np.arange(8) * 45.0, [1, -1] * 4)
GEOMETRIES = {"plus": PLUS, "x": X, "hexa": HEXA, "octo": OCTO}
WIDE = {"hexa": HEXA, "octo": OCTO}


def kkt_ok(A, b, x, tol):
    """x ≥ 0 solves min ‖Ax − b‖ s.t. x ≥ 0 iff g = Aᵀ(Ax − b) ≥ 0 and gᵢxᵢ = 0."""
    g = A.T @ (A @ x - b)
    scale = tol * (1.0 + np.linalg.norm(A) * (np.linalg.norm(A) * np.linalg.norm(x) + np.linalg.norm(b)))
    return (x >= 0).all() and (g >= -scale).all() and (np.abs(g * x) <= scale * (1.0 + np.abs(x))).all()


NNLS_FALLBACKS = []


def nonnegative_lstsq(A, b):
    """(x, ‖Ax − b‖) from SciPy's nnls, or its BVLS where nnls's answer is not optimal."""
    x, _ = nnls(A, b, maxiter=1000)
    if not kkt_ok(A, b, x, 1e-12):
        NNLS_FALLBACKS.append((A, b))
        x = lsq_linear(A, b, bounds=(0, np.inf), method="bvls", tol=1e-15).x
        assert kkt_ok(A, b, x, 1e-12), "neither nnls nor BVLS"
    return x, np.linalg.norm(A @ x - b)


def null_space(W0):
    _, _, Vt = np.linalg.svd(W0)
    return Vt[4:].T                                             # (n, n − 4), orthonormal


def min_norm_reference(W0, v):
    """min ‖s‖ s.t. W0 s = v, s ≥ 0, or None if infeasible: s = s_p + N z with s_p = W0⁺v ⟂ N,
    so ‖s‖² = ‖s_p‖² + ‖z‖², a least-distance program min ‖z‖ s.t. N z ≥ −s_p, solved as
    Lawson–Hanson do (LDP via NNLS of [Gᵀ; hᵀ] against (0, …, 0, 1))."""
    s_p = np.linalg.lstsq(W0, v, rcond=None)[0]
    if W0.shape[1] == 4:
        return s_p if s_p.min() >= -1e-12 * np.linalg.norm(s_p) else None
    G, h = null_space(W0), -s_p
    E = np.vstack([G.T, h[None, :]])
    f = np.zeros(E.shape[0])
    f[-1] = 1.0
    u, _ = nonnegative_lstsq(E, f)
    r = E @ u - f
    if np.linalg.norm(r) < 1e-12:
        return None
    z = -r[:-1] / r[-1]
    return s_p + G @ z


def random_feasible(W0, count, rng, sparsity=0.5):
    """Commands v = W0 s from random s ≥ 0 with some entries 0 (so W0⁺v is often negative)."""
    s = rng.uniform(0.0, 2.0, size=(count, W0.shape[1]))
    s[rng.random(s.shape) < sparsity] = 0.0
    return s @ W0.T


def random_commands(count, rng):
    """Arbitrary commands: positive or negative thrust, torques of either size."""
    v = rng.normal(size=(count, 4)) * [1.0, 1.0, 1.0, 3.0]
    v[: count // 2, 3] = np.abs(v[: count // 2, 3]) * 2
    return v


@pytest.mark.parametrize("name", GEOMETRIES)
def test_feasible_commands_are_reproduced_by_non_negative_squares(name):
    W0, rng = GEOMETRIES[name], np.random.default_rng(1)
    v = random_feasible(W0, 400, rng)
    s, feasible = Allocation(W0).squares(v)
    assert s.shape == (400, W0.shape[1]) and feasible.shape == (400,) and feasible.all()
    assert (s >= 0).all()
    np.testing.assert_allclose(s @ W0.T, v, rtol=0, atol=1e-12 * np.abs(v).max())


@pytest.mark.parametrize("name", WIDE)
def test_squares_is_the_minimum_norm_qp_solution(name):
    W0, rng = WIDE[name], np.random.default_rng(2)
    v = random_feasible(W0, 300, rng)
    s, _ = Allocation(W0).squares(v)
    searched = 0
    for vi, si in zip(v, s):
        ref = min_norm_reference(W0, vi)
        assert ref is not None
        np.testing.assert_allclose(si, np.maximum(ref, 0), rtol=0, atol=1e-9 * np.linalg.norm(ref))
        searched += (np.linalg.pinv(W0) @ vi).min() < -1e-9
    assert searched > 50                              # most of these points needed the search


@pytest.mark.parametrize("name", WIDE)
def test_squares_satisfies_the_kkt_conditions(name):
    """min ½‖s‖² s.t. W0 s = v, s ≥ 0 is solved by s iff s = max(W0ᵀλ, 0) for some λ: on the
    support W0ᵀλ = s, off it W0ᵀλ ≤ 0. λ = λ0 + Z w (Z spanning the λ the support leaves free);
    a w is found, if one exists, by an LP (HiGHS): min t s.t. W0_offᵀ(λ0 + Z w) ≤ t."""
    W0, rng = WIDE[name], np.random.default_rng(3)
    v = random_feasible(W0, 200, rng)
    s, _ = Allocation(W0).squares(v)
    for si in s:
        size = np.linalg.norm(si)
        on = si > 1e-9 * size
        lam0 = np.linalg.lstsq(W0[:, on].T, si[on], rcond=None)[0]
        np.testing.assert_allclose(W0[:, on].T @ lam0, si[on], atol=1e-9 * size)
        _, S, Vt = np.linalg.svd(W0[:, on].T)
        Z = Vt[(S > 1e-9).sum():].T                                # (4, 4 − rank)
        off = W0[:, ~on].T
        if Z.shape[1] == 0:
            assert (off @ lam0 <= 1e-9 * size).all()
            continue
        # Variables (w, t): off Z w − t ≤ −off λ0.
        A = np.hstack([off @ Z, -np.ones((len(off), 1))])
        lp = linprog(np.r_[np.zeros(Z.shape[1]), 1.0], A_ub=A, b_ub=-off @ lam0,
                     bounds=[(None, None)] * Z.shape[1] + [(-1.0, None)], method="highs")
        assert lp.status == 0 and lp.x[-1] <= 1e-9 * size


@pytest.mark.parametrize("name", WIDE)
def test_where_the_pseudo_inverse_is_non_negative_squares_is_it(name):
    W0, rng = WIDE[name], np.random.default_rng(4)
    v = random_feasible(W0, 400, rng, sparsity=0.0)
    direct = v @ np.linalg.pinv(W0).T
    inside = direct.min(axis=1) >= 0
    assert inside.sum() > 100
    s, feasible = Allocation(W0).squares(v[inside])
    assert feasible.all()
    np.testing.assert_allclose(s, direct[inside], rtol=1e-13, atol=1e-14)
    # The minimum-norm solution has no component along the null space of W0.
    np.testing.assert_allclose(s @ null_space(W0), 0.0, atol=1e-12 * np.abs(s).max())


@pytest.mark.parametrize("name", ["plus", "x"])
def test_four_rotors_is_the_inverse(name):
    W0, rng = GEOMETRIES[name], np.random.default_rng(5)
    v = random_commands(300, rng)
    s, feasible = Allocation(W0).squares(v)
    inverse = v @ np.linalg.inv(W0).T
    np.testing.assert_allclose(s[feasible], inverse[feasible], rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(s[~feasible], inverse[~feasible])   # negative entries kept
    np.testing.assert_array_equal(feasible, inverse.min(axis=1) >= 0)
    assert 0 < feasible.sum() < 300


@pytest.mark.parametrize("name", GEOMETRIES)
def test_infeasible_commands_are_flagged_and_keep_the_pseudo_inverse(name):
    W0 = GEOMETRIES[name]
    allocation = Allocation(W0)
    hover = W0 @ np.ones(W0.shape[1])
    cases = np.array([
        [0.0, 0.0, 0.0, -1.0],                                  # negative thrust
        [50.0, 0.0, 0.0, hover[3]],                             # roll torque no rotors reach
        [0.0, 0.0, 30.0, hover[3]],                             # yaw torque no rotors reach
        [1.0, 0.0, 0.0, 0.0],                                   # torque without thrust
    ])
    s, feasible = allocation.squares(cases)
    assert not feasible.any()
    np.testing.assert_allclose(s, cases @ np.linalg.pinv(W0).T, rtol=1e-12, atol=1e-15)
    assert (s.min(axis=1) < 0).all()
    # The reference agrees, and so does SciPy's NNLS (a positive residual).
    for vi in cases:
        assert min_norm_reference(W0, vi) is None
        assert nonnegative_lstsq(W0, vi)[1] > 1e-3


@pytest.mark.parametrize("name", GEOMETRIES)
def test_feasibility_agrees_with_nnls_on_arbitrary_commands(name):
    W0, rng = GEOMETRIES[name], np.random.default_rng(6)
    v = random_commands(400, rng)
    _, feasible = Allocation(W0).squares(v)
    residual = np.array([nonnegative_lstsq(W0, vi)[1] for vi in v])
    clear = np.abs(residual) > 1e-6 * np.linalg.norm(v, axis=1)
    tight = residual < 1e-12 * np.linalg.norm(v, axis=1)
    assert (clear | tight).all()                                 # no point near the boundary
    np.testing.assert_array_equal(feasible, tight)
    assert 0 < feasible.sum() < 400


def test_zero_command_is_zero_squares():
    for W0 in GEOMETRIES.values():
        s, feasible = Allocation(W0).squares(np.zeros(4))
        assert feasible and s.shape == (W0.shape[1],)
        np.testing.assert_array_equal(s, 0.0)
        v_feasible, s = Allocation(W0).nearest(np.zeros(4))
        np.testing.assert_array_equal(v_feasible, 0.0)
        np.testing.assert_array_equal(s, 0.0)


def test_hover_with_just_enough_torque_to_stop_one_rotor():
    """x quad: W0⁻¹v with rotor 0 exactly at 0 (on the boundary of the cone) is feasible; a
    millionth more torque is not."""
    W0 = X
    d = np.linalg.inv(W0) @ np.array([1.0, 0.0, 0.0, 0.0])      # roll torque direction
    t = 1.0 / -d.min()
    v = W0 @ np.ones(4) + t * np.array([1.0, 0.0, 0.0, 0.0])
    allocation = Allocation(W0)
    s, feasible = allocation.squares(v)
    assert feasible and (s >= 0).all() and s.min() < 1e-14
    np.testing.assert_allclose(s @ W0.T, v, atol=1e-14)
    _, feasible = allocation.squares(v + [1e-6 * t, 0, 0, 0])
    assert not feasible


def test_hexa_hover_with_just_enough_torque_to_stop_one_rotor():
    """hexa: W0⁺v with one rotor exactly at 0 is the answer (fast path, the 0 clamped); past it
    the pseudo-inverse goes negative but other speeds still produce v (the QP, against LDP)."""
    W0, pinv = HEXA, np.linalg.pinv(HEXA)
    d = pinv @ np.array([0.0, 1.0, 0.0, 0.0])                   # pitch torque direction
    t = 1.0 / -d.min()
    v = W0 @ np.ones(6) + t * np.array([0.0, 1.0, 0.0, 0.0])
    allocation = Allocation(W0)
    s, feasible = allocation.squares(v)
    assert feasible and (s >= 0).all() and s.min() < 1e-14
    np.testing.assert_allclose(s, np.maximum(pinv @ v, 0), rtol=1e-14, atol=1e-15)
    beyond = v + [0, 0.1 * t, 0, 0]
    s, feasible = allocation.squares(beyond)
    assert (pinv @ beyond).min() < -1e-3 and feasible
    np.testing.assert_allclose(s, np.maximum(min_norm_reference(W0, beyond), 0), atol=1e-9 * np.linalg.norm(s))
    np.testing.assert_allclose(s @ W0.T, beyond, atol=1e-13)


def cone_facets(W0):
    """The facets of the cone {W0 s : s ≥ 0}, as (inward normal c, the columns on cᵀx = 0): c ⟂
    three independent columns with cᵀW0 ≥ 0, by brute force over column triples."""
    n, facets = W0.shape[1], {}
    for triple in combinations(range(n), 3):
        A = W0[:, triple]
        if np.linalg.matrix_rank(A) < 3:
            continue
        c = np.linalg.svd(A.T)[2][-1]
        side = c @ W0
        if (side >= -1e-12).all() or (side <= 1e-12).all():
            c = c if (side >= -1e-12).all() else -c
            on = tuple(np.flatnonzero(np.abs(c @ W0) < 1e-12))
            facets[on] = c
    return [(c, on) for on, c in facets.items()]


@pytest.mark.parametrize("name", WIDE)
def test_boundary_points_are_feasible_and_just_beyond_is_not(name):
    W0, rng = WIDE[name], np.random.default_rng(7)
    allocation = Allocation(W0)
    facets = cone_facets(W0)
    assert facets
    for c, on in facets:
        weights = np.zeros(W0.shape[1])
        weights[list(on)] = rng.uniform(0.5, 1.5, size=len(on))
        v = W0 @ weights                                        # on the facet
        s, feasible = allocation.squares(v)
        assert feasible and (s >= 0).all()
        np.testing.assert_allclose(s @ W0.T, v, atol=1e-12 * np.linalg.norm(v))
        assert np.abs(s[c @ W0 > 1e-9]).max() < 1e-12 * np.linalg.norm(v)   # off-facet rotors stopped
        ref = min_norm_reference(W0, v)
        np.testing.assert_allclose(s, np.maximum(ref, 0), atol=1e-9 * np.linalg.norm(v))
        _, feasible = allocation.squares(v - 1e-7 * np.linalg.norm(v) * c)
        assert not feasible
    # A single rotor alone (an extreme ray) is feasible and is that rotor.
    for i in range(W0.shape[1]):
        s, feasible = allocation.squares(W0[:, i] * 2.5)
        assert feasible
        np.testing.assert_allclose(s, 2.5 * np.eye(W0.shape[1])[i], atol=1e-12)


def check_projection(W0, v, v_feasible, tol):
    """v' is the projection of v onto the cone iff v' is in it, W0ᵀ(v − v') ≤ 0 and v'ᵀ(v − v') = 0."""
    r = v - v_feasible
    assert (W0.T @ r <= tol).all()
    assert abs(v_feasible @ r) <= tol * max(1.0, np.linalg.norm(v))


@pytest.mark.parametrize("name", GEOMETRIES)
def test_nearest_matches_scipy_nnls(name):
    W0, rng = GEOMETRIES[name], np.random.default_rng(8)
    v = random_commands(300, rng)
    allocation = Allocation(W0)
    v_feasible, s = allocation.nearest(v)
    _, feasible = allocation.squares(v)
    assert (~feasible).sum() > 50
    for vi, vf, si in zip(v, v_feasible, s):
        x, rnorm = nonnegative_lstsq(W0, vi)
        np.testing.assert_allclose(np.linalg.norm(vf - vi), rnorm, rtol=0, atol=1e-9 * np.linalg.norm(vi))
        np.testing.assert_allclose(vf, W0 @ x, atol=1e-9 * np.linalg.norm(vi))
        check_projection(W0, vi, vf, 1e-9 * np.linalg.norm(vi))
        assert (si >= 0).all()
        np.testing.assert_allclose(W0 @ si, vf, atol=1e-12 * np.linalg.norm(vi))
    # v' is feasible, and s is its minimum-norm allocation.
    s_again, ok = allocation.squares(v_feasible)
    assert ok.all()
    np.testing.assert_allclose(s, s_again, atol=1e-12 * np.abs(v).max())
    if W0.shape[1] > 4:
        for vf, si in zip(v_feasible[~feasible][:60], s[~feasible][:60]):
            ref = min_norm_reference(W0, vf)
            np.testing.assert_allclose(si, np.maximum(ref, 0), atol=1e-9 * np.linalg.norm(vf) + 1e-15)


@pytest.mark.parametrize("name", GEOMETRIES)
def test_nearest_leaves_feasible_commands_alone(name):
    W0, rng = GEOMETRIES[name], np.random.default_rng(9)
    v = random_feasible(W0, 200, rng)
    allocation = Allocation(W0)
    v_feasible, s = allocation.nearest(v)
    np.testing.assert_array_equal(v_feasible, v)
    np.testing.assert_array_equal(s, allocation.squares(v)[0])


def test_nearest_of_negative_thrust_is_no_thrust():
    for W0 in GEOMETRIES.values():
        v_feasible, s = Allocation(W0).nearest([0.0, 0.0, 0.0, -2.0])
        np.testing.assert_allclose(v_feasible, 0.0, atol=1e-15)
        np.testing.assert_allclose(s, 0.0, atol=1e-15)


@pytest.mark.parametrize("name", ["x", "hexa"])
def test_single_points_and_batches_agree(name):
    W0, rng = GEOMETRIES[name], np.random.default_rng(10)
    allocation = Allocation(W0)
    v = np.vstack([random_feasible(W0, 20, rng), random_commands(20, rng)])
    s, feasible = allocation.squares(v)
    vf, sn = allocation.nearest(v)
    for i, vi in enumerate(v):
        si, fi = allocation.squares(vi)
        assert si.shape == (W0.shape[1],) and np.shape(fi) == ()
        np.testing.assert_allclose(si, s[i], rtol=1e-14, atol=1e-15)
        assert fi == feasible[i]
        vfi, sni = allocation.nearest(vi)
        np.testing.assert_allclose(vfi, vf[i], rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(sni, sn[i], rtol=1e-14, atol=1e-15)
    s3, f3 = allocation.squares(v.reshape(5, 8, 4))
    assert s3.shape == (5, 8, W0.shape[1]) and f3.shape == (5, 8)
    np.testing.assert_array_equal(s3.reshape(40, -1), s)
    empty_s, empty_f = allocation.squares(np.zeros((0, 4)))
    assert empty_s.shape == (0, W0.shape[1]) and empty_f.shape == (0,)


def test_a_chunked_large_batch_agrees_with_an_unchunked_one():
    rng = np.random.default_rng(11)
    v = np.vstack([random_feasible(HEXA, 100_000, rng), random_commands(100_000, rng)])
    whole = Allocation(HEXA, chunk_bytes=2**30)                 # one chunk (~90 MB)
    small = Allocation(HEXA, chunk_bytes=40_000)                # 46 points a chunk
    s_whole, f_whole = whole.squares(v)
    s_small, f_small = small.squares(v)
    np.testing.assert_array_equal(f_small, f_whole)
    np.testing.assert_array_equal(s_small, s_whole)
    some = slice(99_000, 103_000)                                # a mixed stretch for nearest
    np.testing.assert_array_equal(small.nearest(v[some])[0], whole.nearest(v[some])[0])
    np.testing.assert_array_equal(small.nearest(v[some])[1], whole.nearest(v[some])[1])


def test_subset_counts():
    """The square ones search nothing; hexa's opposite pairs make 3 of its 15 four-subsets rank 3."""
    assert Allocation(PLUS).candidate_counts == (0, 16)
    assert Allocation(HEXA).candidate_counts == (12 + 6, 1 + 6 + 15 + 20 + 12)


@pytest.mark.parametrize("W0, message", [
    (np.ones((3, 6)), r"shape \(4, n\), got shape \(3, 6\)"),
    (np.ones(4), r"shape \(4, n\), got shape \(4,\)"),
    (HEXA[:, :3], "4 to 12 columns"),
    (np.ones((4, 13)), "4 to 12 columns"),
    (np.where(np.eye(4, 6) == 1, np.nan, HEXA), "finite"),
    (geometry([(1, 0), (2, 0), (-1, 0), (-2, 0), (3, 0)], [1] * 5), "rank 4.*got rank 2"),
    (np.array([["a"] * 4] * 4), "real numbers"),
])
def test_bad_geometry_is_refused_in_one_line(W0, message):
    with pytest.raises(ValueError, match=message) as error:
        Allocation(W0)
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("keyword", [{"rtol": -1e-12}, {"rtol": "1e-12"}, {"chunk_bytes": 0}, {"chunk_bytes": 1.5}])
def test_bad_settings_are_refused(keyword):
    with pytest.raises(ValueError, match=next(iter(keyword))):
        Allocation(HEXA, **keyword)


@pytest.mark.parametrize("v, message", [
    (np.zeros(3), r"shape \(4,\) or \(\.\.\., 4\).*got shape \(3,\)"),
    (np.zeros((5, 6)), r"got shape \(5, 6\)"),
    (np.float64(1.0), r"got shape \(\)"),
    (np.array([[0, 0, 0, 1], [0, np.inf, 0, 1], [np.nan] * 4]), r"finite, got \[0.0, inf, 0.0, 1.0\] at point 1"),
    (np.array([0, 0, np.nan, 1]), r"finite, got \[0.0, 0.0, nan, 1.0\]$"),
])
def test_bad_commands_are_refused_in_one_line(v, message):
    allocation = Allocation(HEXA)
    for method in (allocation.squares, allocation.nearest):
        with pytest.raises(ValueError, match=message) as error:
            method(v)
        assert "\n" not in str(error.value)
