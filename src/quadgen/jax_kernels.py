"""The extension's tile kernels inside JAX on CPU: f, A, B, step and step_jacobians of a generated
JAX module (generated/jax/<model>.py) with XLA's code for them replaced, on CPU in float64, by a
call of the compiled kernel (an XLA FFI custom call, src/quadgen/ext/xla.c).

Why: XLA on CPU does not fuse a function of many outputs into one loop, so the generated code
reads its inputs again for every output and runs 4–7× slower than the extension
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

# The functions the kernels replace, and which of their arguments are scalars (dt), not points.
KERNEL_FUNCTIONS = {"f": (), "A": (), "B": (), "step": (2,), "step_jacobians": (2,)}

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
    return {name: _with_kernel(getattr(module, name), f"{model}_{name}", scalars)
            for name, scalars in KERNEL_FUNCTIONS.items()}


def _with_kernel(generated: Callable, target: str, scalars: tuple[int, ...]) -> Callable:
    """`generated` with its values from the kernel `target` on CPU in float64."""

    def on_platform(*args):
        if jnp.result_type(float, *args) != jnp.float64 or any(jnp.ndim(args[i]) != 0 for i in scalars):
            return generated(*args)
        return jax.lax.platform_dependent(*args, cpu=_kernel_call(generated, target, scalars), default=generated)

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
        points = [i for i in range(len(args)) if i not in scalars]
        depth = max(jnp.ndim(args[i]) - (2 if in_batched[i] else 1) for i in points)
        lined = list(args)
        for i in points:
            if in_batched[i]:
                a = args[i]
                lined[i] = a.reshape(a.shape[:1] + (1,) * (depth - (a.ndim - 2)) + a.shape[1:])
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


def _kernel_call(generated: Callable, target: str, scalars: tuple[int, ...]) -> Callable:
    """The custom call of `target` with `generated`'s arguments: each point argument as rows
    (n, width), or one row (1, width) when it has no batch axes (the kernel takes it for every
    point), the scalars as float64 scalars; the results reshaped to the batch."""

    def call(*args):
        args = [jnp.asarray(a, jnp.float64) for a in args]
        points = [i for i in range(len(args)) if i not in scalars]
        batch = jnp.broadcast_shapes(*(args[i].shape[:-1] for i in points))
        n = math.prod(batch)
        shapes = jax.eval_shape(generated, *args)  # the results' shapes per point, from the generated code
        shapes = shapes if isinstance(shapes, tuple) else (shapes,)
        tails = [s.shape[len(batch):] for s in shapes]
        if n == 0:
            results = tuple(jnp.zeros(s.shape, jnp.float64) for s in shapes)
        else:
            rows = list(args)
            for i in points:
                a = args[i]
                rows[i] = a.reshape(1, a.shape[-1]) if a.ndim == 1 else (
                    jnp.broadcast_to(a, (*batch, a.shape[-1])).reshape(n, a.shape[-1]))
            flat = jax.ffi.ffi_call(target, [jax.ShapeDtypeStruct((n, math.prod(t)), jnp.float64) for t in tails])(*rows)
            results = tuple(r.reshape(*batch, *t) for r, t in zip(flat, tails))
        return results if len(results) > 1 else results[0]

    return call
