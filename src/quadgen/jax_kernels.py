"""The extension's kernels inside JAX on CPU: f, A, B, step, step_jacobians, rollout and
closed_loop of a generated JAX module (generated/jax/<model>.py) with XLA's code for them
replaced, on CPU in float64, by a call of the compiled kernel (an XLA FFI custom call,
src/quadgen/ext/xla.c).

Why: XLA on CPU does not fuse a function of many outputs into one loop, so the generated code
reads its inputs again for every output and runs 4–8× slower than the extension
(docs/performance.md); the kernel is the extension's own code, the same bits as `load()`'s.

Each function stays what the generated one is to JAX — a pure function for `jax.jit`, `jax.vmap`,
`jax.grad`, `jax.jacfwd` and `lax.scan` — and computes the same values to rounding:
- on other platforms (a GPU), and for arrays that are not float64 (float32, or no
  jax_enable_x64), it is the generated function itself;
- under `jax.vmap` the mapped axis joins the kernel's batch (one call, not one per element);
- its derivatives (of every order) are the generated function's, through `jax.jvp`: the kernel
  gives the values, XLA the derivatives.
Nothing is checked inside (a traced function cannot raise on a value): as the generated code, the
kernel evaluates whatever it is given.
"""

from __future__ import annotations

import functools
import math
import threading
from types import ModuleType
from typing import Callable

import jax
import jax.custom_batching
import jax.numpy as jnp

# The functions the kernels replace, and the rank of a point of each argument: 1 for a vector
# (x, u, p), 2 for a matrix or one per step (K, a schedule), 0 for a scalar (dt).
KERNEL_FUNCTIONS = {
    "f": (1, 1, 1), "A": (1, 1, 1), "B": (1, 1, 1), "step": (1, 1, 0, 1), "step_jacobians": (1, 1, 0, 1),
    "rollout": (1, 2, 0, 1),
    # (x0, K, reference, u_ref, dt, p, limits, bias, feedforward, mixer_p), every one given
    "closed_loop": (1, 2, 2, 1, 0, 1, 1, 1, 2, 1),
}

_registered: set[str] = set()
_registering = threading.Lock()


def accelerated(module: ModuleType, extension: ModuleType | None) -> dict[str, Callable] | None:
    """{name: function} of KERNEL_FUNCTIONS for `module` (generated/jax/<model>.py) over the XLA
    handlers of `extension` (quadgen._ext_<model>); None when the extension is missing or was
    built without them (no jaxlib header when it was compiled)."""
    handlers = getattr(extension, "XLA_HANDLERS", None)
    if not handlers or not all(name in handlers for name in KERNEL_FUNCTIONS):
        return None
    model = extension.model
    with _registering:
        for name in KERNEL_FUNCTIONS:
            target = f"{model}_{name}"
            if target not in _registered:
                jax.ffi.register_ffi_target(target, handlers[name], platform="cpu", api_version=1)
                _registered.add(target)
    made = {name: _with_kernel(getattr(module, name), f"{model}_{name}", KERNEL_FUNCTIONS[name])
            for name in ("f", "A", "B", "step", "step_jacobians", "rollout")}
    made["closed_loop"] = _closed_loop(module, f"{model}_closed_loop")
    return made


def _closed_loop(module: ModuleType, target: str) -> Callable:
    """The generated closed_loop's signature, its defaults filled in by the module's own
    closed_loop_defaults, then the kernel's closed loop: (x0, K flattened, x_ref, u_ref, bias,
    limits, p, mixer_p, dt, steps, reference, feedforward), x_ref unused (the reference of every
    step is given)."""

    def every_argument(x0, K, reference, u_ref, dt, p, limits, bias, feedforward, mixer_p):
        return module.closed_loop(x0, K, reference, u_ref, dt, p, limits, bias, feedforward, mixer_p)

    def kernel_order(x0, K, reference, u_ref, dt, p, limits, bias, feedforward, mixer_p):
        steps = reference.shape[-1] // x0.shape[-1]
        return (x0, K, jnp.zeros((1, x0.shape[-1]), jnp.float64), u_ref, bias, limits, p, mixer_p, dt,
                jnp.asarray(steps, jnp.int64), reference, feedforward)

    given = _with_kernel(every_argument, target, KERNEL_FUNCTIONS["closed_loop"], kernel_order)

    @functools.wraps(module.closed_loop)
    def closed_loop(x0, K, reference, u_ref, dt, p, limits=None, bias=None, feedforward=None, mixer_p=None):
        limits, bias, feedforward, mixer_p = module.closed_loop_defaults(reference, u_ref, p, limits, bias,
                                                                         feedforward, mixer_p)
        return given(x0, K, reference, u_ref, dt, p, limits, bias, feedforward, mixer_p)

    return closed_loop


def _with_kernel(generated: Callable, target: str, ranks: tuple[int, ...], kernel_order: Callable | None = None
                 ) -> Callable:
    """`generated` with its values from the kernel `target` on CPU in float64 (`kernel_order`
    arranges the arguments' rows as the kernel takes them, when not in the same order)."""
    scalars = [i for i, rank in enumerate(ranks) if rank == 0]
    call = _kernel_call(generated, target, ranks, kernel_order)

    def on_platform(*args):
        if jnp.result_type(float, *args) != jnp.float64 or any(jnp.ndim(args[i]) != 0 for i in scalars):
            return generated(*args)
        return jax.lax.platform_dependent(*args, cpu=call, default=generated)

    @jax.custom_batching.custom_vmap
    def batched(*args):
        return on_platform(*args)

    @batched.def_vmap
    def _mapped(size, in_batched, *args):
        """The mapped axis (first, for a mapped argument) as the first of the batch: the other
        arguments' batch axes, lined up behind it, broadcast as they would per element."""
        if any(in_batched[i] for i in scalars):  # a dt per element: XLA's code, mapped
            result = jax.vmap(generated, in_axes=tuple(0 if b else None for b in in_batched), axis_size=size)(*args)
            return result, jax.tree.map(lambda _: True, result)
        depth = max(a.ndim - rank - mapped for a, rank, mapped in zip(args, ranks, in_batched) if rank)
        lined = [a.reshape(a.shape[:1] + (1,) * (depth - (a.ndim - 1 - rank)) + a.shape[1:]) if mapped and rank else a
                 for a, rank, mapped in zip(args, ranks, in_batched)]
        result = batched(*lined)
        return result, jax.tree.map(lambda _: True, result)

    @jax.custom_jvp
    def differentiable(*args):
        return batched(*args)

    @differentiable.defjvp
    def _derivative(primals, tangents):
        return differentiable(*primals), jax.jvp(generated, primals, tangents)[1]

    @functools.wraps(generated)
    def function(*args):
        # Copies (which XLA elides): under jit, vmap of a NumPy array reaches a custom_jvp as a
        # tracer of that array, which JAX 0.10 refuses as a non-canonical constant.
        return differentiable(*(jnp.array(a, copy=True) for a in args))

    return function


def _kernel_call(generated: Callable, target: str, ranks: tuple[int, ...], kernel_order: Callable | None) -> Callable:
    """The custom call of `target` with `generated`'s arguments: each point argument as rows
    (n, size of a point), or one row (1, size) when it has no batch axes (the kernel takes it for
    every point), the scalars as float64 scalars; the results, of the generated function's
    shapes and types, reshaped to the batch."""

    def call(*args):
        args = [jnp.asarray(a, jnp.float64) for a in args]
        batch = jnp.broadcast_shapes(*(a.shape[:a.ndim - rank] for a, rank in zip(args, ranks) if rank))
        n = math.prod(batch)
        shapes = jax.tree.leaves(jax.eval_shape(generated, *args))  # the results', from the generated code
        tails = [s.shape[len(batch):] for s in shapes]
        if n == 0:
            results = [jnp.zeros(s.shape, s.dtype) for s in shapes]
        else:
            rows = [a if rank == 0 else jnp.broadcast_to(a, (batch if a.ndim > rank else ()) + a.shape[a.ndim - rank:])
                    .reshape(n if a.ndim > rank else 1, math.prod(a.shape[a.ndim - rank:])) for a, rank in zip(args, ranks)]
            flat = jax.ffi.ffi_call(target, [jax.ShapeDtypeStruct((n, math.prod(t)), s.dtype)
                                             for t, s in zip(tails, shapes)])(*(kernel_order or (lambda *r: r))(*rows))
            results = [r.reshape(*batch, *t) for r, t in zip(flat, tails)]
        return tuple(results) if len(results) > 1 else results[0]

    return call
