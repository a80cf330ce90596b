"""The explorer target: the page of notes 1.6 — set each rotor's speed, take a time step, see.

A self-contained folder that opens from the file system. Rendered for the model: the page, the
model's JavaScript (the javascript target's script, carried beside the page) and
explorer-config.js, what the application reads of the model besides its script (the global that
script defines, the presets). Copied as they are: the application, explorer.js, an ordinary script
kept in templates/explorer/static/ (the same for every model); and three.js, bundled from the npm
registry into a classic script and vendored under templates/explorer/vendor/ (made by
`make three-bundle`), so that generating needs no network.

The page draws a quadrotor in the notes' plus layout: it needs the model's σ group of four rotors.
"""

from __future__ import annotations

import json
import math

from quadgen import presets
from quadgen.codegen import javascript
from quadgen.codegen.printing import header_lines
from quadgen.codegen.straight_line import StraightLine
from quadgen.model import Model
from quadgen.render import TEMPLATES, render

RENDERED = ("index.html", "explorer-config.js")
# (folder under templates/explorer, file): the application, then the vendored three.js.
COPIED = (("static", "explorer.js"), ("vendor", "three.js"), ("vendor", "three.LICENSE"))


def preset_table(model: Model) -> dict:
    """The shipped presets in name order, as the page takes them: p in the model's order, the
    rotor-speed range [min, max] (max None where the preset sets none) and the source."""
    table = {}
    for name in presets.names():
        data = presets.table(name)
        values, speeds = data["params"], data.get("rotor_speed", {})
        missing = [n for n in model.names("p") if n not in values]
        if missing:
            raise ValueError(f"preset {name}: no params.{missing[0]}, which model {model.name!r} takes")
        top = float(speeds.get("max", math.inf))
        table[name] = {"p": [float(values[n]) for n in model.names("p")],
                       "sigma": [float(speeds.get("min", 0.0)), top if math.isfinite(top) else None],
                       "source": data.get("source", "")}
    return table


def files(model: Model, code: dict[str, StraightLine] | None = None) -> dict[str, str]:
    if len(model.groups.get("sigma", ())) != 4:
        raise ValueError(f"the explorer draws a quadrotor: model {model.name!r} needs a group sigma of 4 rotor speeds")
    out = {f"explorer/{model.name}.js": javascript.script(model, code)}
    # Each name and value as JavaScript (JSON) text, for the template to lay out.
    table = {json.dumps(name): {key: json.dumps(value, ensure_ascii=True) for key, value in preset.items()}
             for name, preset in preset_table(model).items()}
    for name in RENDERED:
        template = f"explorer/{name}.jinja"
        out[f"explorer/{name}"] = render(template, header=header_lines(model, f"templates/{template}"), model=model,
                                         presets=table)
    for folder, name in COPIED:
        out[f"explorer/{name}"] = (TEMPLATES / "explorer" / folder / name).read_text(encoding="utf-8")
    return out
