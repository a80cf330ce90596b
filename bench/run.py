"""`make bench`: the same work through every way there is to evaluate the model, side by side.

Prints Markdown tables of ns per state (medians of several repetitions, all measured in this one
run on this machine) and each one's ratio to quadgen's extension, plus the machine's limits for
the same work: vectorized sin/cos and memory bandwidth; with `--out FILE` writes them to FILE
instead (`make bench`: docs/bench.md, whose figures the README quotes). Speed is never asserted;
`--tiny` runs every path once at tiny sizes so that the benchmark cannot rot (tests/test_bench.py).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import io
import math
import os
import platform
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import time
from importlib import import_module
from pathlib import Path

# OpenBLAS's idle threads spin for a while after any BLAS call and would take a core from the
# two-thread measurement; nothing here needs more than one BLAS thread.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import quadgen  # noqa: E402
from quadgen.backends import generated  # noqa: E402
import attitude  # noqa: E402  (bench/attitude.py)
import clones  # noqa: E402  (bench/clones.py)
import study_rows  # noqa: E402  (bench/study_rows.py)

# The plus airframe's own preset (the timings do not depend on the values).
P = quadgen.Params.preset("hummingbird")
DT = 0.002


def calls_in(call, seconds: float) -> int:
    """How many calls of `call` (after one that warms it) take about `seconds`, at least one."""
    call()
    start, number = time.perf_counter(), 0
    while time.perf_counter() - start < seconds or number < 1:
        call()
        number += 1
    return number


def ns_per_call(call, number: int) -> float:
    start = time.perf_counter()
    for _ in range(number):
        call()
    return (time.perf_counter() - start) / number * 1e9


def median_ns(call, budget: float, repeats: int) -> float:
    """Median over `repeats` of the time of one call, each repetition running ≥ budget / 4 seconds."""
    number = calls_in(call, budget / 4)
    return statistics.median(ns_per_call(call, number) for _ in range(repeats))


def points(n: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 12))
    U = np.tile(np.array([0.0, 0.0, 0.0, P.m * P.g]), (n, 1)) + rng.normal(scale=1e-4, size=(n, 4))
    return X, U


# --- the competitors ---------------------------------------------------------------------------

def quadgen_paths(backend: str):
    model = quadgen.load(backend)
    p = P.array
    return {
        "f": lambda X, U: model.f(X, U, p),
        "A+B": lambda X, U: model.linearize(X, U, p),
        "step": lambda X, U: model.step(X, U, DT, p),
    }


def casadi_paths(to_c: bool, workdir: Path):
    """CasADi at its fastest from Python: `Function.map(N)` with the parameters (and dt) passed
    once, not per state, evaluated through `Function.buffer()` straight on NumPy memory (CasADi's
    DM call path costs ~150 ns more per state in copies), into new result arrays (as quadgen's by
    default) or, under "WORK, preallocated", into the same ones at every call. With `to_c` the
    map is code-generated, compiled -O3 and loaded with `casadi.external`; otherwise CasADi's SX
    virtual machine runs it."""
    import casadi

    made = generated("casadi").functions()
    x, u, q = (casadi.SX.sym(n, made["f"].size1_in(i)) for i, n in enumerate(("x", "u", "p")))
    # A and B as one Function, so that CasADi shares their common subexpressions as quadgen does:
    # dense (every entry written, as quadgen's A and B) and as CasADi's own nonzeros.
    A, B = made["A"](x, u, q), made["B"](x, u, q)
    made["A+B"] = casadi.Function("AB", [x, u, q], [casadi.densify(A), casadi.densify(B)], {"cse": True})
    made["A+B nonzeros"] = casadi.Function("ABnz", [x, u, q], [A, B], {"cse": True})
    shared = {"f": [2], "A+B": [2], "A+B nonzeros": [2], "step": [2, 3]}  # the same for every state
    cache: dict = {}

    @functools.lru_cache(maxsize=None)
    def evaluator(work: str, n: int):
        stem = f"cq_{work.replace('+', '').replace(' ', '_')}_{n}"
        F = made[work].map(stem, "serial", n, shared[work], [])
        if to_c:
            cg = casadi.CodeGenerator(f"{stem}.c")
            cg.add(F)
            cg.generate(f"{workdir}/")
            library = workdir / f"{stem}.so"
            subprocess.run(["gcc", "-O3", "-fPIC", "-shared", str(workdir / f"{stem}.c"), "-o", str(library)],
                           check=True)
            F = casadi.external(stem, str(library))
        return F

    def bound(work: str, X, U, preallocated: bool):
        """A buffer of `work` bound to X and U (once per array pair and mode), and its results:
        the same arrays at every call if `preallocated`, else their shapes."""
        key = (work, id(X), id(U), preallocated)
        if key not in cache:
            cache.clear()
            F = evaluator(work, len(X))
            buffer, evaluate = F.buffer()
            inputs = [X, U, P.array] if work != "step" else [X, U, np.array([DT]), P.array]
            for i, value in enumerate(inputs):
                buffer.set_arg(i, memoryview(np.ascontiguousarray(value)))
            # (N, k) row-major is CasADi's column-major (k, N): the map's layout, without a copy.
            shapes = [(len(X), F.nnz_out(i) // len(X)) for i in range(F.n_out())]
            results = [np.empty(shape) for shape in shapes]
            for i, r in enumerate(results):
                buffer.set_res(i, memoryview(r))
            cache[key] = (buffer, evaluate, inputs, shapes, results)
        return cache[key]

    def call(work: str, preallocated: bool):
        """Results in new arrays at every call (as quadgen's by default), or in the same ones."""
        def run(X, U):
            buffer, evaluate, _, shapes, results = bound(work, X, U, preallocated)
            if not preallocated:
                results = [np.empty(shape) for shape in shapes]
                for i, r in enumerate(results):
                    buffer.set_res(i, memoryview(r))
            evaluate()
            return results
        return run

    return {**{work: call(work, False) for work in shared},
            **{f"{work}, preallocated": call(work, True) for work in shared}}


def lambdify_paths():
    import sympy as sp

    from derivation.quadrotor import derive

    model = derive()
    symbols = [*model.symbols("x"), *model.symbols("u"), *model.symbols("p")]
    compiled = {name: sp.lambdify(symbols, list(model.function(name).expr), "numpy", cse=True) for name in ("f", "A", "B")}
    p = P.array

    def evaluate(name, X, U):
        entries = compiled[name](*X.T, *U.T, *p)
        return np.stack(np.broadcast_arrays(*entries), axis=-1)

    def step(X, U):
        k1 = evaluate("f", X, U)
        k2 = evaluate("f", X + DT / 2 * k1, U)
        k3 = evaluate("f", X + DT / 2 * k2, U)
        k4 = evaluate("f", X + DT * k3, U)
        return X + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    return {"f": lambda X, U: evaluate("f", X, U),
            "A+B": lambda X, U: (evaluate("A", X, U), evaluate("B", X, U)), "step": step}


def numba_paths():
    """An @njit loop over the same equations: the derivation's CSE'd expressions, printed once.
    `error_model="numpy"` lets divisions by zero give inf as in C (numba's default checks every
    division and raises, which costs it half its speed here); no fastmath, as for quadgen."""
    import numba
    from sympy.printing.pycode import PythonCodePrinter

    from derivation.quadrotor import derive
    from quadgen.codegen.straight_line import straight_line

    model = derive()
    printer = PythonCodePrinter()
    source = ["import math"]
    for name in ("f", "A", "B", "rotor_speed_squares_from_inputs", "inputs_from_rotor_speeds"):
        code = straight_line(model, model.function(name))
        lines = [f"def {name}_point({', '.join(a.name for a in code.arguments)}, out):"]
        lines += [f"    {s.name} = {a.name}[{i}]" for a in code.arguments for i, s in code.used(a)]
        lines += [f"    {t.name} = {printer.doprint(v)}" for t, v in code.temporaries]
        lines += [f"    out[{i}] = {printer.doprint(e)}" for i, e in enumerate(code.outputs)]
        source.append("\n".join(lines))
    namespace: dict = {}
    exec("\n\n".join(source), namespace)  # noqa: S102 - our own generated source
    point = {name: numba.njit(error_model="numpy")(namespace[f"{name}_point"])
             for name in ("f", "A", "B", "rotor_speed_squares_from_inputs", "inputs_from_rotor_speeds")}
    f_point, squares_point, mixer_point = point["f"], point["rotor_speed_squares_from_inputs"], point["inputs_from_rotor_speeds"]

    def batch(kernel, size):
        @numba.njit(error_model="numpy")
        def run(X, U, p):
            out = np.empty((X.shape[0], size))
            for i in range(X.shape[0]):
                kernel(X[i], U[i], p, out[i])
            return out
        return run

    @numba.njit(error_model="numpy")
    def step(X, U, p, dt):
        out = np.empty_like(X)
        k1, k2, k3, k4, s = np.empty(12), np.empty(12), np.empty(12), np.empty(12), np.empty(12)
        for i in range(X.shape[0]):
            x = X[i]
            f_point(x, U[i], p, k1)
            for j in range(12):
                s[j] = x[j] + 0.5 * dt * k1[j]
            f_point(s, U[i], p, k2)
            for j in range(12):
                s[j] = x[j] + 0.5 * dt * k2[j]
            f_point(s, U[i], p, k3)
            for j in range(12):
                s[j] = x[j] + dt * k3[j]
            f_point(s, U[i], p, k4)
            for j in range(12):
                out[i, j] = x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        return out

    @numba.njit(error_model="numpy")
    def rk4(x, u, p, dt, out, k1, k2, k3, k4, s):
        f_point(x, u, p, k1)
        for j in range(12):
            s[j] = x[j] + 0.5 * dt * k1[j]
        f_point(s, u, p, k2)
        for j in range(12):
            s[j] = x[j] + 0.5 * dt * k2[j]
        f_point(s, u, p, k3)
        for j in range(12):
            s[j] = x[j] + dt * k3[j]
        f_point(s, u, p, k4)
        for j in range(12):
            out[j] = x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])

    @numba.njit(error_model="numpy")
    def closed_loop(X0, K, x_ref, u_ref, limits, p, dt, steps):
        """The closed loop of quadgen.control, vehicle by vehicle: the same controller (yaw
        wrapped), saturation through the mixer and RK4, keeping the states, inputs and flags."""
        n = X0.shape[0]
        X, U, S = np.empty((n, steps + 1, 12)), np.empty((n, steps, 4)), np.zeros((n, steps), dtype=np.bool_)
        k1, k2, k3, k4, s = np.empty(12), np.empty(12), np.empty(12), np.empty(12), np.empty(12)
        error, command, squares, sigma = np.empty(12), np.empty(4), np.empty(4), np.empty(4)
        low, high = limits[0] ** 2, limits[1] ** 2
        for i in range(n):
            X[i, 0] = X0[i]
            for t in range(steps):
                x = X[i, t]
                for j in range(12):
                    error[j] = x[j] - x_ref[j]
                error[6] -= 2.0 * math.pi * math.ceil((error[6] - math.pi) / (2.0 * math.pi))
                for r in range(4):
                    feedback = 0.0
                    for j in range(12):
                        feedback += K[r, j] * error[j]
                    command[r] = u_ref[r] - feedback
                squares_point(command, p, squares)
                saturated = False
                for r in range(4):
                    clipped = min(max(squares[r], low), high)
                    saturated |= clipped != squares[r]
                    sigma[r] = math.sqrt(clipped)
                mixer_point(sigma, p, U[i, t])
                S[i, t] = saturated
                rk4(x, U[i, t], p, dt, X[i, t + 1], k1, k2, k3, k4, s)
        return X, U, S

    f, A, B = batch(point["f"], 12), batch(point["A"], 144), batch(point["B"], 48)
    p = P.array
    return {"f": lambda X, U: f(X, U, p), "A+B": lambda X, U: (A(X, U, p), B(X, U, p)),
            "step": lambda X, U: step(X, U, p, DT), "closed loop": closed_loop}


def closed_loop_rows(closed_loop_numba, vehicles: int, steps: int, budget: float, rounds: int):
    """The closed loop of `vehicles` vehicles over `steps` steps (the default LQR, rotor limits of
    the preset) in C and in numba, and one open-loop batched step of as many vehicles, in turn:
    rows of ns per vehicle-step, and the ratios."""
    from quadgen import control

    model = quadgen.load()
    design = control.lqr(model, P)
    X0 = np.zeros((vehicles, 12))
    X0[:, :3] = np.random.default_rng(2).normal(scale=0.3, size=(vehicles, 3))
    limits = np.array([P.sigma_min, P.sigma_max])
    ours = model.closed_loop(X0, design, DT, P, steps)
    theirs = closed_loop_numba(X0, design.K, design.x_ref, design.u_ref, limits, P.array, DT, steps)
    agree("numba", "closed loop", theirs[0], ours.x, tolerance=1e-6)
    U = np.tile(model.hover_input(P), (vehicles, 1))
    calls = {"quadgen": lambda: model.closed_loop(X0, design, DT, P, steps),
             "numba": lambda: closed_loop_numba(X0, design.K, design.x_ref, design.u_ref, limits, P.array, DT, steps),
             "step": lambda: model.step(X0, U, DT, P.array)}
    times, ratios = in_turn(calls, budget, rounds)
    per_step = vehicles * steps
    rows = [(f"closed loop, {vehicles} vehicles × {steps} steps (per vehicle-step)", vehicles,
             {"quadgen": times["quadgen"] / per_step, "numba": times["numba"] / per_step}),
            ("one open-loop batched step of the same vehicles (per state)", vehicles, {"quadgen": times["step"] / vehicles})]
    # per vehicle-step over per state: a ratio of medians of calls made in turn
    closed_over_step = ratios["quadgen"] / ratios["step"] * vehicles / per_step
    return rows, {"closed/step": closed_over_step, "numba/closed": ratios["numba"]}


def in_turn(calls: dict, budget: float, rounds: int) -> tuple[dict, dict]:
    """ns per call of each of `calls` (name: call), timed in turn over `rounds` rounds; and the
    median over the rounds of each one's time over the first one's. The load of a shared machine
    drifts between two separate medians, but hardly within one round."""
    number = {name: calls_in(call, budget / 10) for name, call in calls.items()}
    times: dict = {name: [] for name in calls}
    for _ in range(rounds):
        for name, call in calls.items():
            times[name].append(ns_per_call(call, number[name]))
    first = next(iter(calls))
    ratios = {name: statistics.median(t / f for t, f in zip(times[name], times[first])) for name in calls}
    return {name: statistics.median(values) for name, values in times.items()}, ratios


def machine_limits(n: int, budget: float, repeats: int) -> dict[str, float]:
    """ns per state of the unavoidable part of f: 3 sin + 3 cos (NumPy's vectorized ones), and
    moving the state's bytes (x, u in; ẋ out) at this machine's copy bandwidth."""
    angles = np.random.default_rng(0).uniform(-3, 3, 3 * n)
    out = np.empty_like(angles)

    def trig():
        np.sin(angles, out=out)
        np.cos(angles, out=out)

    source, target = np.ones(n * 16), np.empty(n * 16)  # 28 doubles moved ≈ copying 16 (read + write)
    return {"sin+cos": median_ns(trig, budget, repeats) / n,
            "memory": median_ns(lambda: np.copyto(target, source), budget, repeats) / n * 28 / 32}


def c_library(n: int, workdir: Path) -> dict[str, float]:
    """The C library timed from C (bench/bench_c.c), no Python in the loop."""
    binary = workdir / "bench_c"
    subprocess.run(["gcc", "-std=c99", "-O3", f"-I{ROOT / 'generated/c'}", str(ROOT / "bench/bench_c.c"),
                    str(ROOT / "generated/c/plus.c"), "-lm", "-o", str(binary)], check=True)
    done = subprocess.run([str(binary), str(n)], capture_output=True, text=True, check=True)
    return {line.split()[0]: float(line.split()[1]) for line in done.stdout.splitlines()}


def agree(name: str, work: str, result, reference, tolerance: float = 1e-9) -> None:
    """Refuse to time a path whose numbers differ from quadgen's: a fast wrong answer is no
    competitor. The entries of each state are compared sorted, as the layouts differ (CasADi's
    matrices are column-major); `tolerance` is relative (float32 paths get float32's)."""
    def entries(r):
        parts = r if isinstance(r, (list, tuple)) else [r]
        return np.sort(np.concatenate([np.asarray(a).reshape(len(np.asarray(a)), -1) for a in parts], axis=1))
    got, want = entries(result), entries(reference)
    if got.shape != want.shape or not np.allclose(got, want, rtol=tolerance, atol=tolerance * np.abs(want).max()):
        raise SystemExit(f"{name} computes a different {work} from quadgen's: the benchmark would mislead")


def jax_rows(sizes: list[int], rollout_size: tuple[int, int], budget: float, repeats: int):
    """The JAX functions, jit-compiled, beside the extension in this run, timed in turn with it:
    f and step at each size, on arrays already on the device (JAX's best, the results waited
    for), as `load("jax").functions` has them (float64 on CPU: the extension's kernels through
    XLA's FFI), as XLA compiles the generated code alone (what runs on a GPU, and in float32),
    and in float32; through `load("jax")` (NumPy in and out, checked, float64); a lax.scan
    rollout and closed loop; and the time each compilation took (not in the timings: every timed
    call is compiled). Each ratio to the extension is the median of the ratios of calls made in
    turn (a row's times are medians of their own)."""
    import jax

    kernels, model = quadgen.load("jax").functions, quadgen.load()
    xla = {name: getattr(generated("jax"), name) for name in kernels}
    kinds = {"JAX float64": (kernels, np.float64, 0.0), "JAX float64, XLA": (xla, np.float64, 1e-9),
             "JAX float32": (xla, np.float32, 1e-5)}
    rows, compile_seconds = [], {}

    def compiled(functions, work, label, args):
        start = time.perf_counter()
        function = jax.jit(functions[work]).lower(*args).compile()
        compile_seconds[(work, label)] = time.perf_counter() - start
        return function

    def device(dtype, *arrays):
        return [jax.device_put(np.asarray(a, dtype=dtype)) for a in arrays]

    def timed(title, n, calls, per, rounds):
        times, ratios = in_turn(calls, budget, rounds)
        rows.append((title, n, {name: t / per for name, t in times.items()}, ratios))

    with jax.enable_x64(True):
        for work in ("f", "step"):
            for n in sizes:
                X, U = points(n)
                ours = quadgen_paths("extension")[work]
                calls = {"quadgen": functools.partial(ours, X, U)}
                for label, (functions, dtype, tolerance) in kinds.items():
                    x, u, p = device(dtype, X, U, P.array)
                    args = (x, u, p) if work == "f" else (x, u, DT, p)
                    function = compiled(functions, work, label, args)
                    print(f"{work} (jit) N={n} {label}", file=sys.stderr, flush=True)
                    agree(label, work, np.asarray(function(*args)), ours(X, U), tolerance)
                    calls[label] = lambda function=function, args=args: function(*args).block_until_ready()
                theirs = quadgen_paths("jax")[work]
                agree("load('jax')", work, theirs(X, U), ours(X, U), 0.0)
                calls["load('jax')"] = functools.partial(theirs, X, U)
                timed(f"{work} (jit)", n, calls, n, repeats)
        vehicles, steps = rollout_size
        X0, _ = points(vehicles)
        schedule = np.tile(model.hover_input(P), (vehicles, steps, 1)) + np.random.default_rng(2).normal(
            scale=1e-5, size=(vehicles, steps, 4))
        ours = functools.partial(model.rollout, X0, schedule, DT, P.array)
        final = ours()[:, -1]  # each vehicle's state after the last step
        calls = {"quadgen": ours}
        for label, (functions, dtype, tolerance) in kinds.items():
            x0, U, p = device(dtype, X0, schedule, P.array)
            function = compiled(functions, "rollout", label, (x0, U, DT, p))
            print(f"rollout (lax.scan) {vehicles}x{steps} {label}", file=sys.stderr, flush=True)
            # A thousand steps of tumbling vehicles carry the rounding further than one call.
            agree(label, "rollout", np.asarray(function(x0, U, DT, p))[:, -1], final, tolerance * 100)
            calls[label] = lambda function=function, args=(x0, U, DT, p): function(*args).block_until_ready()
        timed(f"rollout (lax.scan), {vehicles} vehicles × {steps} steps (per step)", vehicles, calls,
              vehicles * steps, min(repeats, 3))
        # The default LQR about hover from the same starts, the preset's rotor limits.
        from quadgen import control

        design = control.lqr(model, P)
        limits = np.array([P.sigma_min, P.sigma_max])
        ours = functools.partial(model.closed_loop, X0, design, DT, P, steps, on_singular="stop")
        final = ours().x[:, -1]
        calls = {"quadgen": ours}
        for label, (functions, dtype, tolerance) in kinds.items():
            args = (*device(dtype, X0, design.K, np.broadcast_to(design.x_ref, (steps, 12)), design.u_ref), DT,
                    *device(dtype, P.array, limits, np.zeros(4)))
            function = compiled(functions, "closed_loop", label, args)
            print(f"closed loop (lax.scan) {vehicles}x{steps} {label}", file=sys.stderr, flush=True)
            # The controller is XLA's in every JAX path: to rounding, not the bits.
            agree(label, "closed loop", np.asarray(function(*args)[0])[:, -1], final, max(tolerance, 1e-9) * 100)
            calls[label] = lambda function=function, args=args: function(*args)[0].block_until_ready()
        timed(f"closed loop (lax.scan), {vehicles} vehicles × {steps} steps (per step)", vehicles, calls,
              vehicles * steps, min(repeats, 3))
    return rows, compile_seconds


# --- the table ---------------------------------------------------------------------------------

def table(rows: list[tuple], columns: list[str]) -> str:
    """A row is (work, N, {column: ns}) or, with the ratios to quadgen measured in turn,
    (work, N, {column: ns}, {column: ratio}); otherwise a ratio is of the two medians."""
    head = "| work | N | " + " | ".join(columns) + " |"
    lines = [head, "|" + " --- |" * (len(columns) + 2)]
    for work, n, values, *measured in rows:
        ratios = measured[0] if measured else {}
        base = values.get("quadgen")
        cells = []
        for c in columns:
            v = values.get(c)
            if v is None:
                cells.append("—")
            elif c == "quadgen" or base is None:
                cells.append(f"{v:.1f}")
            else:
                cells.append(f"{v:.1f} ({ratios.get(c, v / base):.1f}×)")
        lines.append(f"| {work} | {n:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def airframe_rows(n: int, budget: float, rounds: int, previous: str | None) -> tuple[list, dict]:
    """The airframes side by side, timed in turn: f and a step of each model (the same expressions
    in u, so the same time is expected), the rotor speeds of n commands near hover (for four
    rotors √(W⁻¹u); for the hexa W⁺u, and beyond it, for commands whose W⁺u has a rotor below
    zero, the least-norm allocation), and, given `previous` (an earlier build's extension), the
    plus model's f and step against it."""
    X, U = points(n)
    rows, ratios = [], {}
    models = {name: quadgen.load(airframe=name) for name in ("plus", "x", "hexa")}
    presets = {"plus": quadgen.Params.preset("hummingbird"), "x": quadgen.Params.preset("crazyflie"),
               "hexa": quadgen.Params.preset("firefly")}
    # x_full (a quaternion, first-order rotors, rotor drag: docs/variants.md) at its own states near
    # hover, in turn with the others: its cost per state.
    full, full_p = quadgen.vehicle("crazyflie_full")
    X_full = full.hover_state(np.zeros(4), full_p) + np.zeros((n, 1))
    X_full[:, 3:6] += np.random.default_rng(4).normal(scale=0.1, size=(n, 3))
    U_full = full.hover_input(full_p) * np.random.default_rng(5).uniform(0.9, 1.1, (n, 1))
    for work in ("f", "step"):
        calls = {name: (lambda m=m: m.f(X, U, P.array)) if work == "f" else (lambda m=m: m.step(X, U, DT, P.array))
                 for name, m in models.items()}
        calls["x_full"] = ((lambda: full.f(X_full, U_full, full_p.array)) if work == "f"
                           else (lambda: full.step(X_full, U_full, DT, full_p.array)))
        times, ratio = in_turn(calls, budget, rounds)
        rows.append((f"{work}, by airframe", n, {f"quadgen {name}": t / n for name, t in times.items()}))
        ratios[work] = ratio
    rng = np.random.default_rng(3)
    speeds = {}
    for name, model in models.items():
        p = presets[name]
        hover = model.hover_input(p)
        near = hover + rng.normal(scale=1e-3, size=(n, 4)) * ([p.l * hover[3] * 0.05] * 3 + [0.0])
        speeds[name] = functools.partial(model.rotor_speeds_from_inputs, near, p)
    hexa, firefly = models["hexa"], presets["hexa"]
    rolled = hexa.hover_input(firefly) + np.column_stack([rng.uniform(1.6, 2.0, n), np.zeros((n, 3))])
    assert (hexa.rotor_speed_squares_from_inputs(rolled, firefly) < 0).any(axis=1).all()
    speeds["hexa, beyond W⁺u"] = functools.partial(hexa.rotor_speeds_from_inputs, rolled, firefly)
    times, _ = in_turn(speeds, budget, rounds)
    rows.append(("rotor speeds from u, near hover (hexa beyond W⁺u: rolled hard)", n,
                 {f"quadgen {name}": t / n for name, t in times.items()}))
    if previous:
        new = import_module("quadgen._ext_plus")  # the modules' own functions, both
        old = clones.extension_from(previous)
        for work, count, _, call in previous_works(X, U):
            times, ratio = in_turn({"quadgen plus": lambda: call(new), "previous build": lambda: call(old)}, budget, rounds)
            rows.append((f"{work}, plus against the previous build", count, {k: v / count for k, v in times.items()}))
            ratios[f"{work} previous"] = ratio
    return rows, ratios


def previous_works(X, U) -> list:
    """What the plus model's extension is timed at against another build's (an earlier one, or one
    clone alone), each (work, states computed per call, doubles each state moves to or from
    memory, call of a module): f, a step and A+B of the n points, the step Jacobians of a tenth of
    them, and a rollout and the default LQR's closed loop of (up to) 1,000 vehicles over 100 steps."""
    from quadgen import control

    p = P.array
    design = control.lqr(quadgen.load(airframe="plus"), P)
    vehicles, steps = min(1000, len(X)), 100
    X0 = X[:vehicles] * 0.1
    schedule = np.tile(design.u_ref, (vehicles, steps, 1))
    limits, bias = np.array([P.sigma_min, P.sigma_max]), np.zeros(len(design.u_ref))
    few = max(1, len(X) // 10)
    # x and u in and the result out; with A and B out instead; a kept step: its x and u.
    nx, nu = X.shape[1], U.shape[1]
    point, jacobians, kept = 2 * nx + nu, nx + nu + nx * (nx + nu), nx + nu
    return [("f", len(X), point, lambda ext: ext.f(X, U, p)),
            ("step", len(X), point, lambda ext: ext.step(X, U, DT, p)),
            ("A+B", few, jacobians, lambda ext: ext.linearize(X[:few], U[:few], p)),
            ("step_jacobians", few, jacobians, lambda ext: ext.step_jacobians(X[:few], U[:few], DT, p)),
            ("rollout", vehicles * steps, kept, lambda ext: ext.rollout(X0, schedule, DT, p)),
            ("closed loop", vehicles * steps, kept,
             lambda ext: ext.closed_loop(X0, design.K.ravel(), design.x_ref, design.u_ref, bias, limits, p, p, DT, steps))]


def on_threads(ext, count: int, call):
    """`call` with the extension module `ext` set to `count` threads first."""
    def run():
        ext.threads(count)
        call()
    return run


def thread_table(sizes: list[int], budget: float, rounds: int) -> str:
    """f and a step of the plus model's extension on one thread and on two, timed in turn at each
    batch size: where the pool's split pays (a batch below two of a function's grain, the fewest
    points a thread is given, stays on one thread whatever the setting)."""
    model, ext = quadgen.load(), import_module("quadgen._ext_plus")
    lines = ["| work | N | 1 thread | 2 threads | throughput of 2 over 1 |", "| --- | --- | --- | --- | --- |"]
    for work in ("f", "step"):
        for n in sizes:
            X, U = points(n)
            call = (lambda: model.f(X, U, P.array)) if work == "f" else (lambda: model.step(X, U, DT, P.array))
            times, ratios = in_turn({1: on_threads(ext, 1, call), 2: on_threads(ext, 2, call)}, budget, rounds)
            lines.append(f"| {work} | {n:.0e} | {times[1] / n:.2f} | {times[2] / n:.2f} | {1 / ratios[2]:.2f}× |")
    ext.threads(0)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return "\n".join([*lines, f"\nns per state, timed in turn; load average {load:.1f} when it ended (two threads "
                                "gain only where a second core is free)."])


def one_core_table(modules: dict, casadi_c: dict, X, U, budget: float, rounds: int) -> list[str]:
    """f and the RK4 step of each clone on one thread, timed in turn with CasADi's map→C (serial:
    one core) and with the least that reading x and u and writing a fresh result costs from Python
    (`X + U[:, :1]`): the per-core goals of the AVX2 work, as ratios measured side by side."""
    n = len(X)
    lines = ["| work | clone | ns per state, 1 thread | CasADi map→C | × faster than CasADi | "
             "fresh-result limit | × limit |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for work, call in [("f", lambda m: m.f(X, U, P.array)), ("step", lambda m: m.step(X, U, DT, P.array))]:
        calls = {level: on_threads(m, 1, functools.partial(call, m)) for level, m in modules.items()}
        calls["CasADi map→C"] = functools.partial(casadi_c[work], X, U)
        calls["limit"] = lambda: X + U[:, :1]
        times, _ = in_turn(calls, budget, rounds)
        for level in modules:
            state, theirs, limit = times[level] / n, times["CasADi map→C"] / n, times["limit"] / n
            lines.append(f"| {work} | {level} | {state:.2f} | {theirs:.2f} | {theirs / state:.1f}× | "
                         f"{limit:.2f} | {state / limit:.2f} |")
    for m in modules.values():
        m.threads(0)
    return lines


def clone_tables(n: int, budget: float, rounds: int, workdir: Path, casadi_c: dict) -> str:
    """A table per instruction-set clone this CPU runs (bench/clones.py), each work's ns per state
    beside the memory limit for the bytes it moves (this machine's copy bandwidth) and the default
    build's time, every clone and the default build timed in turn; then every clone's f and step on
    one core against CasADi's map→C and the fresh-result limit (`one_core_table`)."""
    name, flags = clones.cpu()
    chosen = clones.levels(flags)
    modules = {"default build": import_module("quadgen._ext_plus"),
               **{level: clones.extension_from(path) for level, path in clones.build(workdir, chosen).items()}}
    X, U = points(n)
    source, target = np.ones(n * 16), np.empty(n * 16)
    per_double = median_ns(lambda: np.copyto(target, source), budget, rounds) / (n * 32)  # read + write
    rows = {level: [] for level in modules}
    for work, count, moves, call in previous_works(X, U):
        times, ratios = in_turn({level: (lambda m=m: call(m)) for level, m in modules.items()}, budget, rounds)
        for level in modules:
            state = times[level] / count
            rows[level].append(f"| {work} | {count:.0e} | {state:.2f} | {moves * per_double:.2f} | "
                               f"{state / (moves * per_double):.2f} | {ratios[level]:.2f} |")
    header = ("| work | N | ns per state | memory limit | × limit | × default build |\n"
              "| --- | --- | --- | --- | --- | --- |")
    has = [level for level, needs, _ in clones.LEVELS if needs and needs <= flags]
    text = [f"CPU: {name}; instruction sets: {', '.join(has) or 'the baseline alone'}; the default build runs "
            f"its {chosen[0][0]} clone. Each clone built alone (bench/clones.py) and timed in turn with the "
            "default build; memory limit: the doubles each state moves at this machine's copy bandwidth."]
    for level in modules:
        if level != "default build":
            text += [f"\n### {level}\n", header, *rows[level]]
    one_core = one_core_table({k: m for k, m in modules.items() if k != "default build"}, casadi_c, X, U, budget, rounds)
    text += ["\n### Each clone on one core\n", *one_core,
             f"\nN = {n:.0e}, timed in turn; load average {os.getloadavg()[0]:.1f} when it ended."]
    return "\n".join(text)


def arguments() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiny", action="store_true", help="every path once at tiny sizes (for the tests)")
    parser.add_argument("--jax", action="store_true", help="the JAX table alone (beside the extension, as in the full run)")
    parser.add_argument("--previous", metavar="SO", help="an earlier build's extension module file (quadgen/_ext_plus*.so): "
                                                         "the plus model's f, step, step_jacobians, rollout and "
                                                         "closed loop timed in turn against it")
    parser.add_argument("--out", metavar="FILE", type=Path,
                        help="write the tables to FILE (`make bench`: docs/bench.md, which the README quotes), "
                             "replaced whole at the end, instead of printing them")
    return parser


def main() -> None:
    parser = arguments()
    args = parser.parse_args()
    if args.jax and args.out:
        parser.error("--jax times the JAX table alone; --out takes a whole run")
    if args.out is None:
        measure(args)
        return
    load_before = os.getloadavg()
    tables = io.StringIO()
    with contextlib.redirect_stdout(tables):
        measure(args)
    write(args.out, tables.getvalue(), load_before)


def write(path: Path, tables: str, load_before: tuple[float, ...]) -> None:
    """The tables as a page: a comment first saying when, and under what load, they were measured
    (these machines are shared), then the tables, replaced whole (written beside, then renamed)."""
    load = f"{load_before[0]:.1f} before, {os.getloadavg()[0]:.1f} after"
    command = " ".join(["bench/run.py", *sys.argv[1:]])
    head = (f"<!-- The output of `make bench` ({command}) on {time.strftime('%Y-%m-%d', time.gmtime())}, "
            f"{os.cpu_count()} cores, load average {load}: absolute times drift between runs on a shared host; "
            f"the ratios are timed in turn. The README's performance figures are this page's "
            f"(tests/test_docs.py). -->\n")
    partial = path.with_name(f".{path.name}.partial")
    partial.write_text(head + tables)
    os.replace(partial, path)


def measure(args: argparse.Namespace) -> None:
    """Runs the benchmark that `args` asks for and prints its tables."""
    sizes = [1, 10] if args.tiny else [1, 1_000, 100_000, 1_000_000]
    budget, repeats = (0.001, 1) if args.tiny else (0.2, 5)
    jax_sizes, jax_rollout = ([10], (3, 4)) if args.tiny else ([100_000, 1_000_000], (10_000, 1000))
    if args.jax:
        print("# quadgen benchmark: the JAX target beside the extension (ns per state; × the extension's time)")
        print_jax(*jax_rows(jax_sizes, jax_rollout, budget, repeats))
        return
    workdir = Path(tempfile.mkdtemp(prefix="quadgen-bench-"))
    paths = {
        "quadgen": quadgen_paths("extension"),
        "quadgen numpy": quadgen_paths("numpy"),
        "CasADi SX": casadi_paths(False, workdir),
        "CasADi map→C": casadi_paths(True, workdir),
        "lambdify": lambdify_paths(),
        "numba": numba_paths(),
    }
    # The slower paths stop at the size where one call takes seconds; dense A+B stops at 1e5 for all
    # but quadgen (a 1e6 batch is 1.5 GB of output).
    largest = {"CasADi SX": 10_000, "lambdify": 100_000, "quadgen numpy": 100_000}
    rows = []
    for work in ("f", "A+B", "step"):
        for n in sizes:
            X, U = points(n)
            values = {}
            for name, funcs in paths.items():
                if n > largest.get(name, 10**9) or (work == "A+B" and n > 100_000 and name != "quadgen"):
                    continue
                print(f"{work} N={n} {name}", file=sys.stderr, flush=True)
                if n <= 1000:
                    agree(name, work, funcs[work](X, U), paths["quadgen"][work](X, U))
                values[name] = median_ns(lambda: funcs[work](X, U), budget, repeats if n < 10**6 else 3) / n
            if n == sizes[-1] or n >= 100_000:
                if work == "f":
                    values.update(machine_limits(n, budget, repeats))
            rows.append((work, n, values))
    n_c = sizes[-1] if args.tiny else 100_000
    c_times = c_library(n_c, workdir)
    for work, value in c_times.items():
        rows.append((f"{work} (C library, from C)", n_c, {"quadgen": value}))

    model = quadgen.load()
    ext = __import__("quadgen._ext_plus", fromlist=["_ext"])
    X, U = points(sizes[-2] if args.tiny else 100_000)
    nonzeros = {"quadgen": lambda: model.linearize(X, U, P.array, nonzeros=True),
                "CasADi map→C": lambda: paths["CasADi map→C"]["A+B nonzeros"](X, U)}
    agree("CasADi map→C", "A+B nonzeros", nonzeros["CasADi map→C"](), nonzeros["quadgen"]())
    rows.append(("A+B, nonzeros only", len(X),
                 {name: median_ns(run, budget, repeats) / len(X) for name, run in nonzeros.items()}))
    # With results preallocated, as CasADi's buffers are: quadgen's out= against them, in turn.
    f_out, step_out = np.empty_like(X), np.empty_like(X)
    AB_out = (np.empty((len(X), 12, 12)), np.empty((len(X), 12, 4)))
    casadi_c = paths["CasADi map→C"]
    for work, mine in [("f", lambda: model.f(X, U, P.array, out=f_out)),
                       ("A+B", lambda: model.linearize(X, U, P.array, out=AB_out)),
                       ("step", lambda: model.step(X, U, DT, P.array, out=step_out))]:
        theirs = functools.partial(casadi_c[f"{work}, preallocated"], X, U)
        times, _ = in_turn({"quadgen": mine, "CasADi map→C": theirs}, budget, repeats)
        rows.append((f"{work}, results preallocated (out=)", len(X), {k: v / len(X) for k, v in times.items()}))
    X1, U1, f1_out = X[:1].copy(), U[:1].copy(), np.empty((1, 12))
    times, _ = in_turn({"quadgen": lambda: model.f(X1, U1, P.array, out=f1_out),
                        "CasADi map→C": functools.partial(casadi_c["f, preallocated"], X1, U1)}, budget, repeats)
    rows.append(("f, results preallocated (out=)", 1, times))
    x1, u1, out = X[0].copy(), U[0].copy(), np.empty(12)
    one, one_ratio = in_turn({"fresh": lambda: model.f(x1, u1, P.array),
                              "out": lambda: model.f(x1, u1, P.array, out=out)}, budget, repeats)
    rows.append(("f, one point, a fresh result", 1, {"quadgen": one["fresh"]}))
    rows.append(("f, one point, result into out=", 1, {"quadgen": one["out"]}))
    X, U = points(sizes[-1])

    step_1e6 = lambda: model.step(X, U, DT, P.array)  # noqa: E731
    timings, speedup = in_turn({1: on_threads(ext, 1, step_1e6), 2: on_threads(ext, 2, step_1e6)}, budget,
                               3 if args.tiny else 21)
    ext.threads(0)
    rows.append(("step, 1 thread", len(X), {"quadgen": timings[1] / len(X)}))
    rows.append(("step, 2 threads", len(X), {"quadgen": timings[2] / len(X)}))

    vehicles, steps = (3, 4) if args.tiny else (1000, 1000)
    X0, _ = points(vehicles)
    schedule = np.tile(model.hover_input(P), (vehicles, steps, 1))
    rollout = median_ns(lambda: model.rollout(X0, schedule, DT, P.array), budget, repeats) / (vehicles * steps)
    single = median_ns(lambda: model.step(X0, schedule[:, 0], DT, P.array), budget, repeats) / vehicles
    rows.append((f"rollout, {vehicles} vehicles × {steps} steps (per step)", vehicles, {"quadgen": rollout}))
    rows.append(("one batched step of the same vehicles", vehicles, {"quadgen": single}))

    closed_table, closed_ratios = closed_loop_rows(paths["numba"]["closed loop"], *((5, 4) if args.tiny else (10_000, 1000)),
                                                   budget, 3 if args.tiny else 5)
    airframe_table, airframe_ratios = airframe_rows(sizes[-2] if args.tiny else 100_000, budget,
                                                    3 if args.tiny else 15, args.previous)
    clone_section = clone_tables(sizes[-2] if args.tiny else 100_000, budget, 3 if args.tiny else 9, workdir,
                                 paths["CasADi map→C"])
    thread_section = thread_table(sizes if args.tiny else [1_000, 10_000, 30_000, 100_000, 1_000_000], budget,
                                  3 if args.tiny else 9)
    study_section = study_rows.section(args.tiny)  # before JAX: its threads stay behind in this process
    attitude_section = attitude.section(args.tiny)
    jax_table, compile_seconds = jax_rows(jax_sizes, jax_rollout, budget, repeats)

    columns = ["quadgen", "quadgen numpy", "CasADi SX", "CasADi map→C", "lambdify", "numba", "sin+cos", "memory"]
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor())
    print(f"# quadgen benchmark: ns per state (lower is better; × is the ratio to quadgen)\n")
    print(f"CPU: {cpu}, {os.cpu_count()} cores; Python {platform.python_version()}, NumPy {np.__version__}; "
          f"extension compiled with `{sysconfig.get_config_var('CC')}` and the flags of setup.py\n")
    print(table(rows, columns))
    print(f"\nsin+cos: NumPy's vectorized sin and cos of the 3 angles of a state; memory: moving the bytes "
          f"of x and u in and ẋ out at this machine's copy bandwidth. Rollout: {rollout / single:.2f} × the "
          f"time of single batched steps; 2 threads: {1 / speedup[2]:.2f} × the throughput of one; one "
          f"point into out=: {one_ratio['out']:.2f} × the time with a fresh result (medians of the ratios "
          f"of calls made in turn).")
    print("\n## Closed loop (quadgen.control)\n")
    print(table(closed_table, ["quadgen", "numba"]))
    print(f"\nThe default LQR about hover flown with the preset's rotor limits, the states, inputs and saturation "
          f"flags of every step kept: {closed_ratios['closed/step']:.2f} × the time per state of one open-loop "
          f"batched step; numba's loop over the same equations and controller {closed_ratios['numba/closed']:.2f} × "
          f"quadgen's (timed in turn).")
    print("\n## Airframes side by side\n")
    print(table(airframe_table, ["quadgen plus", "quadgen x", "quadgen hexa", "quadgen x_full",
                                 "quadgen hexa, beyond W⁺u", "previous build"]))
    compared = "; ".join(f"{work}: x {r['x']:.2f}×, hexa {r['hexa']:.2f}× plus's, x_full {r['x_full'] / r['x']:.2f}× x's"
                         for work, r in airframe_ratios.items() if "previous" not in work)
    previous = "".join(f"; {work.removesuffix(' previous')}: the previous build {r['previous build']:.2f}× this plus's"
                       for work, r in airframe_ratios.items() if "previous" in work)
    print(f"\nEach row timed in turn (medians of the ratios of calls made in turn): {compared}{previous}. Rotor "
          f"speeds: √(W⁻¹u) for four rotors, W⁺u for the hexa near hover, and its least-norm allocation for "
          f"commands rolled beyond what W⁺u allocates (quadgen.allocation).")
    print("\n## Instruction-set clones (the plus model's extension)\n")
    print(clone_section)
    print("\n## Threads: two against one, by batch size\n")
    print(thread_section)
    print_jax(jax_table, compile_seconds)
    print("\n## Studies (quadgen.study)\n")
    print(study_section)
    print("\n## Attitude integration (docs/attitude-integration.md)\n")
    print(attitude_section)


def print_jax(jax_table, compile_seconds) -> None:
    print("\n## JAX, jit-compiled on this CPU, beside the extension\n")
    print(table(jax_table, ["quadgen", "JAX float64", "JAX float64, XLA", "JAX float32", "load('jax')"]))
    import jax

    compiled = ", ".join(f"{work} {seconds:.2f} s ({label.removeprefix('JAX ')})"
                         for (work, label), seconds in compile_seconds.items())
    print(f"\nJAX {jax.__version__} on {jax.devices()[0].platform}; arrays on the device, results waited for. JAX "
          f"float64: load('jax').functions, the extension's kernels called by XLA (its FFI) on CPU; XLA: the "
          f"generated code compiled by XLA alone (its own threads; what a GPU runs); float32: XLA's code; "
          f"load('jax'): NumPy float64 in and out, checked. Each row timed in turn with the extension, its "
          f"ratios the medians of the ratios in turn. Compilation, the last of each (not in the times): {compiled}.")


if __name__ == "__main__":
    main()
