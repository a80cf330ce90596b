"""`out=` sharing memory with an input, in every backend: the result is what it would be in a fresh
array, copied into out (docs/bad-input.md). Every case puts the inputs and out into one buffer;
the buffer afterwards must be exactly the buffer with the result (computed from copies of the
inputs, without out) written into out's part, in order for linearize's two, and nothing else."""

import zlib

import numpy as np
import pytest

import quadgen
from quadgen.codegen import RUNTIME_BACKENDS

BACKENDS = RUNTIME_BACKENDS  # every target that has a runtime backend
P = quadgen.Params.preset("crazyflie")
N = 37  # four whole tiles and a short one
WIDTH = {"x": 12, "u": 4, "p": 8}
RESULT = {"f": (12,), "step": (12,), "A": (12, 12), "B": (12, 4), "A_nonzeros": (29,), "B_nonzeros": (6,),
          "linearize": ((12, 12), (12, 4)), "linearize_nonzeros": ((29,), (6,)), "step_jacobians": ((12, 12), (12, 4))}


def call(model, name, x, u, p, out=None):
    if name.startswith("step"):
        return getattr(model, name)(x, u, 0.01, p, out=out)
    if name.startswith("linearize"):
        return model.linearize(x, u, p, nonzeros=name.endswith("nonzeros"), out=out)
    return getattr(model, name)(x, u, p, out=out)


def shapes(name, n):
    """The shape of each result of `name` for n points (n < 0: one point)."""
    each = RESULT[name] if name.startswith("linearize") or name == "step_jacobians" else (RESULT[name],)
    return [shape if n < 0 else (n, *shape) for shape in each]


# (name, where each argument is in the buffer: an offset in float64 values, and its number of
# points, -1 for one point; an argument not named is a fresh array of N points).
CASES = [
    ("step", {"x": (0, N), "out": (12, N)}, "out one point ahead of x (buf[:N], buf[1:])"),
    ("step", {"x": (12, N), "out": (0, N)}, "out one point behind x"),
    ("step", {"x": (5, N), "out": (0, N)}, "out a few values behind x"),
    ("f", {"x": (0, N), "out": (12, N)}, "f's out one point ahead of x"),
    ("f", {"x": (3, N), "out": (0, N)}, "f's out a few values behind x"),
    ("step", {"u": (7, N), "out": (0, N)}, "u a view into out"),
    ("f", {"p": (30, -1), "out": (0, N)}, "p, one point, a view into out"),
    ("step", {"p": (50, N), "out": (0, N)}, "p, a batch, a view into out"),
    ("step", {"x": (36, -1), "out": (0, N)}, "x, one point, a row of out"),
    ("A", {"x": (100, N), "out": (0, N)}, "x a view into A's out"),
    ("B", {"u": (20, N), "out": (0, N)}, "u a view into B's out"),
    ("A_nonzeros", {"x": (40, N), "out": (0, N)}, "x a view into A_nonzeros's out"),
    ("B_nonzeros", {"x": (0, N), "out": (100, N)}, "B_nonzeros's out a view into x"),
    ("linearize", {"x": (N * 144 + 10, N), "out": [(0, N), (N * 144, N)]}, "x a view into B's out"),
    ("linearize", {"out": [(0, N), (N * 100, N)]}, "A's out and B's out overlapping"),
    ("linearize_nonzeros", {"u": (9, N), "out": [(0, N), (N * 29, N)]}, "u a view into A's out"),
    ("linearize_nonzeros", {"out": [(0, N), (N * 20, N)]}, "A's and B's nonzeros overlapping"),
    ("step_jacobians", {"x": (N * 144 + 10, N), "out": [(0, N), (N * 144, N)]}, "x a view into du's out"),
    ("step_jacobians", {"out": [(0, N), (N * 100, N)]}, "dx's out and du's out overlapping"),
    ("step", {"x": (0, N), "out": (0, N)}, "out is x: computed in place"),
    ("f", {"x": (0, N), "out": (0, N)}, "f's out is x"),
    ("step", {"x": (0, -1), "out": (0, -1)}, "out is x, one point"),
    ("step", {"x": (0, 20_000), "out": (12, 20_000)}, "a batch large enough for threads, out ahead of x"),
]


def inputs(rng, n):
    """Points away from gimbal lock and a valid parameter vector, n of each (n < 0: one)."""
    count = max(n, 1)
    x = rng.normal(size=(count, 12)) * 0.3
    u = rng.normal(size=(count, 4)) * 0.01 + [0, 0, 0, P.m * P.g]
    p = np.tile(P.array, (count, 1)) * rng.uniform(0.9, 1.1, (count, 8))
    return {name: value if n >= 0 else value[0] for name, value in {"x": x, "u": u, "p": p}.items()}


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name, layout, label", CASES, ids=[case[2] for case in CASES])
def test_out_sharing_memory_with_an_input_gets_the_fresh_result(backend, name, layout, label):
    model = quadgen.load(backend, airframe=P.airframe)
    rng = np.random.default_rng(zlib.crc32(label.encode()))
    outs = layout["out"] if isinstance(layout["out"], list) else [layout["out"]]
    n = max(points for _, points in [*outs, *(layout.get(a, (0, 0)) for a in WIDTH)])
    n = n if n > 0 else -1
    given = inputs(rng, n)
    result_shapes = shapes(name, n)
    ends = [offset + int(np.prod(shape)) for (offset, _), shape in zip(outs, result_shapes)]
    ends += [offset + WIDTH[a] * max(points, 1) for a, (offset, points) in layout.items() if a != "out"]
    buffer = rng.normal(size=max(ends) + 16)  # and values after the last, which must stay

    def view(offset, shape):
        return buffer[offset:offset + int(np.prod(shape))].reshape(shape)

    arguments = {}
    for a in WIDTH:
        if a in layout:
            offset, points = layout[a]
            arguments[a] = view(offset, (WIDTH[a],) if points < 0 else (points, WIDTH[a]))
            arguments[a][...] = given[a][0] if points < 0 and given[a].ndim == 2 else given[a]
        else:
            arguments[a] = given[a]
    copies = {a: np.array(v, copy=True) for a, v in arguments.items()}
    fresh = call(model, name, copies["x"], copies["u"], copies["p"])
    fresh = fresh if isinstance(fresh, tuple) else (fresh,)
    expected = buffer.copy()
    for (offset, _), shape, value in zip(outs, result_shapes, fresh):  # in order, as assignments
        expected[offset:offset + int(np.prod(shape))] = value.ravel()

    out_views = [view(offset, shape) for (offset, _), shape in zip(outs, result_shapes)]
    returned = call(model, name, arguments["x"], arguments["u"], arguments["p"],
                    out=tuple(out_views) if len(out_views) == 2 else out_views[0])
    returned = returned if isinstance(returned, tuple) else (returned,)
    assert all(r is o for r, o in zip(returned, out_views))
    np.testing.assert_array_equal(buffer, expected)
