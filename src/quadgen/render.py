"""The one jinja2 environment every generated file is rendered with: templates under `templates/`.

Strict about undefined names, so a template and its context cannot drift apart silently; the
whitespace settings let templates be indented like the code they emit.
"""

from __future__ import annotations

import functools
from pathlib import Path

TEMPLATES = Path(__file__).resolve().parents[2] / "templates"


@functools.lru_cache(maxsize=None)
def environment():
    import jinja2
    import sympy

    if not TEMPLATES.is_dir():
        raise FileNotFoundError(
            f"no templates at {TEMPLATES}: generating code needs a checkout of quadgen, not an installed wheel"
        )
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["latex"] = sympy.latex
    env.filters["pyfloat"] = lambda value: repr(float(value))  # exact, whatever the locale
    return env


def render(template: str, **context) -> str:
    """Render `templates/<template>`; the template's own path is passed on for its header."""
    return environment().get_template(template).render(template=f"templates/{template}", **context)
