"""The explorer target: the page of notes 1.6 — set each rotor's speed, take a time step, see.

A self-contained folder that opens from the file system, for every model generated beside it.
Per model, its JavaScript (the javascript target's script, carried beside the page, which adds
itself to the global `quadgenModels` with its airframe). Shared by all models, rendered for the
set of models in the tree: the page, which loads every model's script, and explorer-config.js,
what the application reads besides the scripts (the models, the presets and the airframe each
belongs to). Copied as they are: the application, explorer.js, an ordinary script kept in
templates/explorer/static/ (the same for every model); and three.js, bundled from the npm
registry into a classic script and vendored under templates/explorer/vendor/ (made by
`make three-bundle`), so that generating needs no network.
"""

from __future__ import annotations

import json
import math

from quadgen import presets
from quadgen.codegen import javascript
from quadgen.control.weights import Tolerances
from quadgen.codegen.printing import source_header
from quadgen.codegen.straight_line import StraightLine
from quadgen.model import Model
from quadgen.render import TEMPLATES, render

RENDERED = ("index.html", "explorer-config.js")
# (folder under templates/explorer, file): the application, then the vendored three.js.
COPIED = (("static", "lqr.js"), ("static", "explorer.js"), ("vendor", "three.js"), ("vendor", "three.LICENSE"))


def preset_table(parameter_names: tuple[str, ...]) -> dict:
    """The shipped presets in name order, as the page takes them: p in the model's order, the
    rotor-speed range [min, max] (max None where the preset sets none), the airframe and source."""
    table = {}
    for name in presets.names():
        data = presets.table(name)
        values, speeds = data["params"], data.get("rotor_speed", {})
        missing = [n for n in parameter_names if n not in values]
        if missing:
            raise ValueError(f"preset {name}: no params.{missing[0]}, which the models take")
        top = float(speeds.get("max", math.inf))
        table[name] = {"p": [float(values[n]) for n in parameter_names],
                       "sigma": [float(speeds.get("min", 0.0)), top if math.isfinite(top) else None],
                       "airframe": data.get("airframe", ""), "source": data.get("source", "")}
    return table


def bryson_table(kinds) -> dict:
    """What the page's LQR weighs by Bryson's rule, from quadgen.control's defaults (Tolerances())
    and the model's kinds of state: per state [name, kind, tolerance], and the fraction of each
    rotor's hover thrust."""
    tolerances = Tolerances()
    return {"tolerances": [[name, kind, tolerances.of_kind(kind)] for name, kind in kinds.items()],
            "rotorThrust": tolerances.rotor_thrust}


def files(model: Model, code: dict[str, StraightLine] | None = None) -> dict[str, str]:
    """The model's script beside the page."""
    if "sigma" not in model.groups:
        raise ValueError(f"the explorer draws a multirotor: model {model.name!r} needs a group sigma of rotor speeds")
    return {f"explorer/{model.name}.js": javascript.script(model, code)}


def shared_files(models: list[str], parameter_names: tuple[str, ...], kinds, source: str) -> dict[str, str]:
    """The page and its configuration for the models `models` (sorted names), whose scripts lie
    beside it; `parameter_names`: p in the models' order (the same for all); `source`: the
    derivation that made them; `kinds`: what each state is (the models' metadata KINDS)."""
    # Each name and value as JavaScript (JSON) text, for the template to lay out.
    table = {json.dumps(name): {key: json.dumps(value, ensure_ascii=True) for key, value in preset.items()}
             for name, preset in preset_table(parameter_names).items()}
    out = {}
    for name in RENDERED:
        template = f"explorer/{name}.jinja"
        out[f"explorer/{name}"] = render(template, header=source_header(source, f"templates/{template}"),
                                         models=models, parameter_names=parameter_names, presets=table,
                                         bryson={key: json.dumps(value, ensure_ascii=False) for key, value in bryson_table(kinds).items()})
    for folder, name in COPIED:
        out[f"explorer/{name}"] = (TEMPLATES / "explorer" / folder / name).read_text(encoding="utf-8")
    return out
