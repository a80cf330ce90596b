"""Each flight's draws: its own generator, `SeedSequence(seed, spawn_key=(i,))`, so that flight i
is the same whichever chunk, worker or run draws it, and can be drawn again alone.

A flight draws, in the study's order of its distributions, one standard normal and one uniform in
[0, 1) each (one call of each for the whole flight), takes the normal for a normal distribution
and the uniform for a uniform one, and draws a quantity again, from its own generator, until it
lies within its cuts.
"""

from __future__ import annotations

import numpy as np

from quadgen.backends import metadata
from quadgen.study.spec import Study


def generator(study: Study, flight: int) -> np.random.Generator:
    """Flight `flight`'s own generator."""
    return np.random.default_rng(np.random.SeedSequence(study.seed, spawn_key=(flight,)))


def draw(study: Study, first: int, stop: int) -> dict[str, np.ndarray]:
    """The drawn quantities of flights [first, stop): each varied column (n,)."""
    count, distributions = stop - first, study.distributions
    if not distributions:
        return {}
    generators = [generator(study, i) for i in range(first, stop)]
    normal = np.empty((count, len(distributions)))
    uniform = np.empty((count, len(distributions)))
    for row, rng in enumerate(generators):
        normal[row] = rng.standard_normal(len(distributions))
        uniform[row] = rng.random(len(distributions))
    drawn = {}
    for j, distribution in enumerate(distributions):
        primitive = normal[:, j] if distribution.kind == "normal" else uniform[:, j]
        values = distribution.centre + distribution.scale * primitive
        for row in np.flatnonzero(~distribution.admits(values)):  # rare: the cuts keep most of it
            values[row] = _again(distribution, generators[row])
        drawn[distribution.column] = values
    return drawn


def _again(distribution, rng: np.random.Generator) -> float:
    while True:
        primitive = rng.standard_normal() if distribution.kind == "normal" else rng.random()
        value = distribution.centre + distribution.scale * primitive
        if distribution.admits(np.array([value]))[0]:
            return value


def vehicles(study: Study, drawn: dict[str, np.ndarray], count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(p (n, n_p), x0 (n, n_x), bias (n, n_u)): the nominal ones with the drawn columns put in."""
    names = metadata(study.airframe).NAMES
    arrays = {"p": (study.params.array, names["p"]), "start": (study.x0, names["x"]), "bias": (study.bias, names["u"])}
    made = {prefix: np.tile(nominal, (count, 1)) for prefix, (nominal, _) in arrays.items()}
    for column, values in drawn.items():
        prefix, name = column.split(".")
        made[prefix][:, arrays[prefix][1].index(name)] = values
    return made["p"], made["start"], made["bias"]
