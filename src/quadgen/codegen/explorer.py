"""The explorer target: the page of notes 1.6 — set each rotor's speed, take a time step, see.

A folder that opens from the file system, beside the javascript target's (../javascript/), whose
scripts the page loads: each model's <model>.js (which adds itself to the global `quadgenModels`
with its layout and airframe) and algorithms.js; the explorer target writes those too, so that
each is written once. Shared by all models, rendered for the set of models in the tree: the page,
which loads every model's script, and explorer-config.js, what the application reads besides the
scripts (the models, the presets and the airframe each belongs to, the LQR's weights). Copied as
they are: the application, explorer.js, the bundle of the modules in templates/explorer/src/
(made by `make explorer-bundle`, the same for every model) in templates/explorer/static/; and
three.js, bundled from the npm registry into a classic script and vendored under
templates/explorer/vendor/ (made by `make three-bundle`), so that generating needs no network.
"""

from __future__ import annotations

import json

from quadgen.codegen import javascript
from quadgen.codegen.printing import source_header
from quadgen.codegen.straight_line import StraightLine
from quadgen.model import Model
from quadgen.render import TEMPLATES, render

RENDERED = ("index.html", "explorer-config.js")
# (folder under templates/explorer, file): the application's bundle, then the vendored three.js.
COPIED = (("static", "explorer.js"), ("vendor", "three.js"), ("vendor", "three.LICENSE"))


def files(model: Model, code: dict[str, StraightLine] | None = None) -> dict[str, str]:
    """The scripts the page loads for the model: the javascript target's (../javascript/)."""
    if "sigma" not in model.groups:
        raise ValueError(f"the explorer draws a multirotor: model {model.name!r} needs a group sigma of rotor speeds")
    return javascript.files(model, code)


def shared_files(models: list[str], parameter_names: tuple[str, ...], source: str, presets: dict,
                 bryson: dict) -> dict[str, str]:
    """The page and its configuration for the models `models` (sorted names), whose scripts lie
    in ../javascript/; `parameter_names`: p in the models' order (the same for all); `source`: the
    derivation that made them; `presets` and `bryson`: the vehicle's tables the page reads, as
    quadgen.explorer_tables makes them (codegen knows no vehicle)."""
    # Each name and value as JavaScript (JSON) text, for the template to lay out.
    table = {json.dumps(name): {key: json.dumps(value, ensure_ascii=True) for key, value in preset.items()}
             for name, preset in presets.items()}
    out = {}
    for name in RENDERED:
        template = f"explorer/{name}.jinja"
        out[f"explorer/{name}"] = render(template, header=source_header(source, f"templates/{template}"),
                                         models=models, parameter_names=parameter_names, presets=table,
                                         bryson={key: json.dumps(value, ensure_ascii=False) for key, value in bryson.items()})
    for folder, name in COPIED:
        out[f"explorer/{name}"] = (TEMPLATES / "explorer" / folder / name).read_text(encoding="utf-8")
    return out
