"""The JAX target: pure jax.numpy functions (quadgen._jax) that jit, vmap, grad and lax.scan take.

The same straight-line code as the NumPy target, printed over jax.numpy, and assembled without
writing into arrays (JAX's are immutable), so that every function is one traceable expression of
its arguments.
"""

from __future__ import annotations

from quadgen.codegen.printing import header_lines, template_context
from quadgen.codegen.python_printers import jax_printer
from quadgen.codegen.straight_line import StraightLine
from quadgen.model import Model
from quadgen.render import render


def files(model: Model, code: dict[str, StraightLine]) -> dict[str, str]:
    shared = template_context(model, jax_printer(), code)
    return {
        f"jax/{name}": render(f"jax/{template}", header=header_lines(model, f"templates/jax/{template}"), **shared)
        for name, template in (("__init__.py", "__init__.py.jinja"), (f"{model.name}.py", "model.py.jinja"))
    }
