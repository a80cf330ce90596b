"""Derivations with one hostile name or text each, for the tests of what may reach a template."""

import dataclasses

import sympy as sp

from derivation import quadrotor as q

HOSTILE = {
    "quote": 'q1"); system("rm -rf ~',
    "newline": "q1\n#include <stdlib.h>",
    "comment": "q1*/ int x; /*",
    "include": "#include",
    "space": "q 1",
    "c_keyword": "int",
    "python_keyword": "lambda",
    "js_reserved": "function",
    "generated_name": "out",
    "lane_index": "k",  # the extension's tiles' lane index
    "group_name": "x",
}
HOSTILE_TEXT = {
    "description_comment": "position */ system(\"ls\"); /*",
    "description_newline": "position\n#include <stdio.h>",
    "description_quote": 'position"); system("ls',
    "description_triple_quote": 'position """ import os',
}


def _with_first_state(model, **changes):
    """The model with its first state changed, and renamed where the model names it (the states
    its metrics measure, its wrapped ones, the free ones and the kinds of each)."""
    first, *rest = model.groups["x"]
    changed = dataclasses.replace(first, **changes)
    groups = {**model.groups, "x": (changed, *rest)}
    renamed = {kind: tuple(changed.name if name == first.name else name for name in getattr(model, kind))
               for kind in ("wrapped", "position", "attitude", "free")}
    kinds = {changed.name if name == first.name else name: kind for name, kind in model.kinds.items()}
    return dataclasses.replace(model, groups=groups, kinds=kinds, **renamed)


def derive_with_name(kind):
    return lambda: _with_first_state(q.derive(), symbol=sp.Symbol(HOSTILE[kind], real=True))


def derive_with_text(kind):
    return lambda: _with_first_state(q.derive(), description=HOSTILE_TEXT[kind])


for _kind in HOSTILE:
    globals()[f"name_{_kind}"] = derive_with_name(_kind)
for _kind in HOSTILE_TEXT:
    globals()[f"text_{_kind}"] = derive_with_text(_kind)


def float_constant():
    """The derivation with gravity scaled by a float constant that 15 digits would not round-trip."""
    model = q.derive()
    factor = sp.Float(1 / 3)
    f = model.f.copy()
    f[5] = f[5].xreplace({q.g: q.g * factor})
    functions = tuple(dataclasses.replace(fn, expr=f) if fn.name == "f" else fn for fn in model.functions)
    return dataclasses.replace(model, functions=functions)
