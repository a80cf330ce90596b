/*
 * The explorer's LQR about hover, computed in the page so that edited parameters and another dt get
 * their own gains: the same design as quadgen.control.lqr(model, p, dt=dt) (discrete LQR on the
 * exact zero-order hold of the linearization, Bryson's default weights), written for 12 × 12.
 *
 *     (Ad, Bd)  = the top blocks of exp([[A, B], [0, 0]] dt)            (Van Loan)
 *     Q, R      = Bryson's rule from the tolerances in explorer-config.js (quadgen.control.Tolerances)
 *     P         = Q + Adᵀ P Ad − Adᵀ P Bd (R + Bdᵀ P Bd)⁻¹ Bdᵀ P Ad     (the Riccati recursion, to its fixed point)
 *     K         = (R + Bdᵀ P Bd)⁻¹ Bdᵀ P Ad
 *
 * An ordinary script copied as it is beside the page: in a browser it sets the global explorerLqr,
 * in Node require() returns the same object (so it is checked outside the browser too).
 */
(function (root, factory) {
    if (typeof module === "object" && module.exports) module.exports = factory();
    else root.explorerLqr = factory();
})(typeof globalThis !== "undefined" ? globalThis : this, function () {
    "use strict";

    // ---- small dense linear algebra: matrices as arrays of rows ----

    const identity = (n) => Array.from({ length: n }, (_, i) => Array.from({ length: n }, (__, j) => (i === j ? 1 : 0)));
    const transpose = (M) => M[0].map((_, j) => M.map((row) => row[j]));
    const add = (M, N) => M.map((row, i) => row.map((value, j) => value + N[i][j]));
    const scaled = (M, s) => M.map((row) => row.map((value) => value * s));
    const symmetric = (M) => M.map((row, i) => row.map((value, j) => 0.5 * (value + M[j][i])));

    function multiply(M, N) {
        const columns = N[0].length;
        return M.map((row) => {
            const out = new Array(columns).fill(0);
            row.forEach((entry, k) => {
                if (entry === 0) return;
                const other = N[k];
                for (let j = 0; j < columns; ++j) out[j] += entry * other[j];
            });
            return out;
        });
    }

    /** The largest absolute column sum (the 1-norm, what the Padé bound is stated in). */
    const norm1 = (M) => Math.max(...transpose(M).map((column) => column.reduce((sum, value) => sum + Math.abs(value), 0)));
    const largest = (M) => Math.max(...M.map((row) => Math.max(...row.map(Math.abs))));

    /** X with M X = N (N: rows, any number of columns), by Gaussian elimination with partial pivoting. */
    function solve(M, N) {
        const n = M.length, a = M.map((row, i) => [...row, ...N[i]]), width = a[0].length;
        for (let k = 0; k < n; ++k) {
            let pivot = k;
            for (let i = k + 1; i < n; ++i) if (Math.abs(a[i][k]) > Math.abs(a[pivot][k])) pivot = i;
            if (a[pivot][k] === 0) throw new RangeError("lqr: a singular matrix in a linear solve");
            [a[k], a[pivot]] = [a[pivot], a[k]];
            for (let i = k + 1; i < n; ++i) {
                const factor = a[i][k] / a[k][k];
                if (factor === 0) continue;
                for (let j = k; j < width; ++j) a[i][j] -= factor * a[k][j];
            }
        }
        const X = Array.from({ length: n }, () => new Array(width - n).fill(0));
        for (let i = n - 1; i >= 0; --i) {
            for (let j = 0; j < width - n; ++j) {
                let sum = a[i][n + j];
                for (let k = i + 1; k < n; ++k) sum -= a[i][k] * X[k][j];
                X[i][j] = sum / a[i][i];
            }
        }
        return X;
    }

    // ---- the matrix exponential: scaling and squaring with the [13/13] Padé approximant ----

    // Higham (2005), "The scaling and squaring method for the matrix exponential revisited": the
    // coefficients of the degree-13 Padé approximant and the 1-norm up to which it is accurate to
    // double precision (SciPy's expm uses the same).
    const PADE13 = [64764752532480000, 32382376266240000, 7771770303897600, 1187353796428800, 129060195264000,
        10559470521600, 670442572800, 33522128640, 1323241920, 40840800, 960960, 16380, 182, 1];
    const THETA13 = 5.371920351148152;

    function expm(M) {
        const n = M.length, norm = norm1(M);
        const squarings = norm > THETA13 ? Math.ceil(Math.log2(norm / THETA13)) : 0;
        const X = scaled(M, 2 ** -squarings), I = identity(n);
        const X2 = multiply(X, X), X4 = multiply(X2, X2), X6 = multiply(X4, X2);
        const c = PADE13, sum = (terms) => terms.reduce((total, [s, T]) => add(total, scaled(T, s)), scaled(I, 0));
        const odd = multiply(X, add(multiply(X6, sum([[c[13], X6], [c[11], X4], [c[9], X2]])),
                                    sum([[c[7], X6], [c[5], X4], [c[3], X2], [c[1], I]])));
        const even = add(multiply(X6, sum([[c[12], X6], [c[10], X4], [c[8], X2]])),
                         sum([[c[6], X6], [c[4], X4], [c[2], X2], [c[0], I]]));
        let E = solve(add(even, scaled(odd, -1)), add(even, odd));
        for (let k = 0; k < squarings; ++k) E = multiply(E, E);
        return E;
    }

    /** (Ad, Bd): the exact zero-order hold of ẋ = A x + B u over dt, from exp([[A, B], [0, 0]] dt). */
    function discretize(A, B, dt) {
        const n = A.length, m = B[0].length;
        const augmented = Array.from({ length: n + m }, (_, i) => new Array(n + m).fill(0));
        for (let i = 0; i < n; ++i) {
            for (let j = 0; j < n; ++j) augmented[i][j] = A[i][j] * dt;
            for (let j = 0; j < m; ++j) augmented[i][n + j] = B[i][j] * dt;
        }
        const E = expm(augmented);
        return { Ad: E.slice(0, n).map((row) => row.slice(0, n)), Bd: E.slice(0, n).map((row) => row.slice(n)) };
    }

    // ---- the weights: Bryson's rule, from the tolerances quadgen.control.Tolerances holds ----

    /** (Q, R) = (diag(1/x_tol²), diag(1/u_tol²)). A state's tolerance is its kind's (`tolerances`:
     * [prefix of its name, kind, tolerance], the first matching prefix wins, as quadgen.control's
     * weights read them); input i's is the most a change of ±rotorThrust in every rotor's hover
     * thrust makes of it: rotorThrust Σ_j |W_ij| σ*_j² (W: 4 × n rows, σ*²: the hover squares). */
    function bryson(stateNames, tolerances, rotorThrust, W, hoverSquares) {
        const Q = identity(stateNames.length).map((row, i) => {
            const match = tolerances.find(([prefix]) => stateNames[i].startsWith(prefix));
            if (!match) throw new RangeError(`lqr: no tolerance for the state ${stateNames[i]}`);
            return row.map((value) => value / (match[2] * match[2]));
        });
        const reach = W.map((row) => rotorThrust * row.reduce((sum, w, j) => sum + Math.abs(w) * hoverSquares[j], 0));
        if (!reach.every((value) => value > 0)) {
            throw new RangeError("lqr: the hover input is 0 (g = 0?), so a fraction of the rotors' hover thrust weighs nothing");
        }
        const R = identity(reach.length).map((row, i) => row.map((value) => value / (reach[i] * reach[i])));
        return { Q, R };
    }

    // ---- the discrete Riccati equation ----

    /** The fixed point P of the Riccati recursion P ← Q + AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA from P = 0,
     * by doubling: each iteration takes the horizon from 2^k steps to 2^(k+1) (the structure-
     * preserving doubling algorithm: H_k is the recursion's P after 2^k steps), so that slow modes
     * (small dt, many steps to converge) cost a few iterations instead of thousands. */
    function riccati(A, B, Q, R, tolerance = 1e-15, most = 64) {
        const n = A.length, I = identity(n);
        let Ak = A, G = multiply(B, solve(R, transpose(B))), H = Q;
        for (let k = 1; k <= most; ++k) {
            const W = add(I, multiply(G, H));
            const WA = solve(W, Ak), WGAt = solve(W, multiply(G, transpose(Ak)));
            const next = symmetric(add(H, multiply(transpose(Ak), multiply(H, WA))));
            G = symmetric(add(G, multiply(Ak, WGAt)));
            Ak = multiply(Ak, WA);
            const change = largest(add(next, scaled(H, -1)));
            H = next;
            if (!H.every((row) => row.every(Number.isFinite))) break;
            if (change <= tolerance * largest(H)) return { P: H, doublings: k };
        }
        throw new RangeError("lqr: the Riccati recursion did not converge (is the hover stabilizable with these parameters?)");
    }

    /** ‖AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q‖ (largest entry): how far P is from solving the equation. */
    function residual(A, B, Q, R, P) {
        const At = transpose(A), PB = multiply(P, B);
        const gain = solve(add(R, multiply(transpose(B), PB)), multiply(transpose(PB), A));
        const equation = add(add(multiply(At, multiply(P, A)), scaled(P, -1)), add(scaled(multiply(multiply(At, PB), gain), -1), Q));
        return largest(equation);
    }

    /** The gains K (4 × 12) of the discrete LQR for (Ad, Bd, Q, R), with P and how it was found. */
    function gains(A, B, dt, weights) {
        const { Ad, Bd } = discretize(A, B, dt);
        const { P, doublings } = riccati(Ad, Bd, weights.Q, weights.R);
        const PB = multiply(P, Bd);
        const K = solve(add(weights.R, multiply(transpose(Bd), PB)), multiply(transpose(PB), Ad));
        return { K, P, Ad, Bd, doublings, residual: residual(Ad, Bd, weights.Q, weights.R, P) };
    }

    return { expm, discretize, bryson, riccati, residual, gains, multiply, solve };
});
