"""Parameter sets p: presets with sources, TOML files, validation.

A parameter set belongs to a model (an airframe's), whose generated metadata names its
parameters, their order, units, what each admits and which have a standard value (gravity):
`Params` takes its fields from there. Every generated function takes p at run time; a `Params`
converts to the float64 array they take (`np.asarray(params)` or `params.array`). The
rotor-speed range is kept beside p, for sliders and clipping; it is not an input of the model.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

import numpy as np

from quadgen.backends import DEFAULT_MODEL, inadmissible, metadata
from quadgen.errors import ParamsError, admitted, message
from quadgen.presets import names as preset_names
from quadgen.presets import table as preset_table
from quadgen.userfiles import printable, read_toml, shown

# The parameters, their units and what each admits, of the model a parameter set of no airframe
# ("": any) is read for (the notes' model; every built-in model has these parameters).
RULES = metadata().PARAMETER_RULES
NAMES = tuple(name for name, _, _ in RULES)
UNITS = {name: unit for name, unit, _ in RULES}
# What a parameter set carries beside the model's parameters.
DESCRIPTION = ("sigma_min", "sigma_max", "name", "source", "airframe")


def layout(airframe: str = "") -> tuple[tuple, dict]:
    """(rules, standard values) of the parameters of `airframe`'s model (the notes' for "")."""
    meta = metadata(airframe or DEFAULT_MODEL)
    # a model generated before its metadata had standard values has none
    return meta.PARAMETER_RULES, getattr(meta, "PARAMETER_DEFAULTS", {})


def finite_number(value, where: str) -> float:
    """A number of a user's file (TOML), as a float: a ParamsError naming `where` for anything
    else (a bool, a string) and for an infinite or NaN value."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParamsError(f"{where}: expected a number, got {type(value).__name__} {shown(value)}")
    value = _float(value, f"{where}: expected a finite number")
    if not math.isfinite(value):
        raise ParamsError(f"{where}: expected a finite number, got {value}")
    return value


def _float(value, expected: str) -> float:
    """float(value), or a ParamsError `expected, got …` for an integer beyond float64 (float()
    overflows on those)."""
    try:
        return float(value)
    except OverflowError:
        raise ParamsError(f"{expected}, got an integer too large for a float (about 1e{int(math.log10(abs(value)))})") from None


def check_values(values, where: str = "p", rules=RULES) -> None:
    """Every parameter physically valid, by what the model says each admits (`rules`, the
    backends' rule): finite, and positive or ≥ 0 (g may be 0: free fall in orbit)."""
    hit = inadmissible(np.array([values], dtype=np.float64), rules)
    if hit is not None:
        name, unit, admits = rules[hit[1]]
        value = float(values[hit[1]])
        if not math.isfinite(value):
            raise ParamsError(f"{where}: {name} must be finite, got {value}")
        raise ParamsError(message("parameter", argument=where, admitted=admitted(name, unit, admits), value=value,
                                  where=""))


class Params:
    """One vehicle's parameters in SI units, in its model's order, with where they come from and
    the airframe they belong to ("" for any: a model of another airframe refuses the others).

    Params(m=…, l=…, …, airframe="x"): a keyword for each parameter of the airframe's model
    (its metadata's PARAMETER_RULES, `parameter_names` once made; those with a standard value,
    such as g, may be left out), and
    sigma_min, sigma_max (the rotor-speed range, rad/s), name, source. Keyword-only, so that no
    one passes the values positionally in the wrong order; immutable, each value readable by its
    name (`params.m`).
    """

    __slots__ = ("_values", "_array", *DESCRIPTION)

    def __init__(self, *, sigma_min: float = 0.0, sigma_max: float = math.inf, name: str = "custom",
                 source: str = "", airframe: str = "", **values):
        for field, value in (("name", name), ("source", source), ("airframe", airframe)):
            if not isinstance(value, str):
                raise TypeError(f"Params: {field} must be a str, got {type(value).__name__} {shown(value)}")
            object.__setattr__(self, field, value)
        rules, defaults = layout(airframe)
        names = tuple(n for n, _, _ in rules)
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise TypeError(f"Params: unexpected keyword {unknown[0]!r} (the parameters are {', '.join(names)})")
        missing = [n for n in names if n not in values and n not in defaults]
        if missing:
            raise TypeError(f"Params: missing the keyword {missing[0]!r} (the parameters are {', '.join(names)})")
        where = f"Params {shown(name)}"
        taken = {}
        for field, value in (*((n, values.get(n, defaults.get(n))) for n in names),
                             ("sigma_min", sigma_min), ("sigma_max", sigma_max)):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ParamsError(f"{where}: {field} must be a number, got {type(value).__name__} {shown(value)}")
            taken[field] = _float(value, f"{where}: {field} must be finite")
        check_values([taken[n] for n in names], where, rules)
        if not 0 <= taken["sigma_min"] < taken["sigma_max"]:
            raise ParamsError(f"{where}: need 0 ≤ sigma_min < sigma_max, got [{taken['sigma_min']}, {taken['sigma_max']}]")
        object.__setattr__(self, "sigma_min", taken["sigma_min"])
        object.__setattr__(self, "sigma_max", taken["sigma_max"])
        object.__setattr__(self, "_values", {n: taken[n] for n in names})
        # Memory no one can write: NumPy refuses to set the writeable flag of an array over bytes.
        values = np.array([taken[n] for n in names], dtype=np.float64).tobytes()
        object.__setattr__(self, "_array", np.frombuffer(values, dtype=np.float64))

    def __getattr__(self, name: str) -> float:
        try:
            return object.__getattribute__(self, "_values")[name]
        except KeyError:
            raise AttributeError(f"Params has no parameter {name!r} (its parameters are "
                                 f"{', '.join(self._values)})") from None

    # Frozen as a frozen dataclass is, with its error.
    def __setattr__(self, name: str, value) -> None:
        raise dataclasses.FrozenInstanceError(f"cannot assign to field {name!r}: use params.replace({name}=...)")

    def __delattr__(self, name: str) -> None:
        raise dataclasses.FrozenInstanceError(f"cannot delete field {name!r}")

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The parameters, in the model's order: what `array` holds."""
        return tuple(self._values)

    def fields(self) -> dict:
        """Every value by keyword: the parameters, then sigma_min, sigma_max, name, source, airframe."""
        return {**self._values, **{field: getattr(self, field) for field in DESCRIPTION}}

    def __eq__(self, other) -> bool:
        return type(other) is type(self) and self.fields() == other.fields()

    def __hash__(self) -> int:
        return hash(tuple(self.fields().items()))

    def __repr__(self) -> str:
        return f"Params({', '.join(f'{key}={value!r}' for key, value in self.fields().items())})"

    @property
    def array(self) -> np.ndarray:
        """p as the (8,) read-only float64 array every generated function takes."""
        return self._array

    def __array__(self, dtype=None, copy=None):
        if copy or (dtype is not None and np.dtype(dtype) != np.float64):
            if copy is False:
                raise ValueError(f"Params: p is float64; converting it to {np.dtype(dtype)} needs a copy")
            return self._array.astype(np.float64 if dtype is None else dtype)  # a new, writeable array
        return self._array

    # Every copy is made by the constructor, from the fields, so it is as valid and as read-only as
    # the original; copy and deepcopy of an immutable value are the value itself.
    def __reduce__(self):
        return functools.partial(type(self), **self.fields()), ()

    def __copy__(self) -> "Params":
        return self

    def __deepcopy__(self, memo) -> "Params":
        return self

    def replace(self, **changes) -> "Params":
        """A copy with the values `changes` names changed (checked as the constructor checks)."""
        return type(self)(**{**self.fields(), **changes})

    @classmethod
    def presets(cls) -> tuple[str, ...]:
        return preset_names()

    @classmethod
    def preset(cls, name: str) -> "Params":
        """A shipped vehicle, its sources cited in its TOML file and its `airframe` named:
        `crazyflie` (x), `firefly` (hexa), `hummingbird` (plus)."""
        if name not in cls.presets():
            raise ParamsError(f"no preset {name!r}; presets: {', '.join(cls.presets())}")
        return cls._from_table(preset_table(name), f"preset {name}")

    @classmethod
    def from_toml(cls, path: str | Path) -> "Params":
        """Read a parameter file: `[params]` with every parameter of its airframe's model (numbers,
        SI units; for the built-in models m, g, l, k_f, k_m, J1, J2, J3), optional `[rotor_speed]`
        min and max in rad/s, optional `name`, `source` and `airframe`."""
        return cls._from_table(read_toml(path, ParamsError), printable(path))

    @classmethod
    def _from_table(cls, data: dict, where: str) -> "Params":
        unknown = set(data) - {"name", "source", "airframe", "params", "rotor_speed"}
        if unknown:
            raise ParamsError(f"{where}: unknown key {shown(sorted(unknown)[0])} "
                              "(expected name, source, airframe, [params], [rotor_speed])")
        values = {}
        for key in ("name", "source", "airframe"):
            if key in data:
                if not isinstance(data[key], str):
                    raise ParamsError(f"{where}: key {key!r}: expected a string")
                values[key] = data[key]
        try:
            rules, _ = layout(values.get("airframe", ""))
        except ValueError as error:  # a model not generated here
            raise ParamsError(f"{where}: key 'airframe': {error}") from None
        names, units = tuple(n for n, _, _ in rules), {n: unit for n, unit, _ in rules}
        table = data.get("params")
        if not isinstance(table, dict):
            raise ParamsError(f"{where}: missing table [params] with {', '.join(names)}")
        extra, missing = set(table) - set(names), [n for n in names if n not in table]
        if extra:
            raise ParamsError(f"{where}: unknown key {shown('params.' + sorted(extra)[0])} (expected {', '.join(names)})")
        if missing:
            raise ParamsError(f"{where}: missing key 'params.{missing[0]}' ({units[missing[0]]})")
        values.update({n: finite_number(table[n], f"{where}: key 'params.{n}'") for n in names})
        speeds = data.get("rotor_speed", {})
        if not isinstance(speeds, dict) or set(speeds) - {"min", "max"}:
            raise ParamsError(f"{where}: [rotor_speed] takes min and max (rad/s) only")
        for key, field in (("min", "sigma_min"), ("max", "sigma_max")):
            if key in speeds:
                values[field] = finite_number(speeds[key], f"{where}: key 'rotor_speed.{key}'")
        try:
            return cls(**values)
        except ParamsError as error:
            reason = str(error).removeprefix(f"Params {shown(values.get('name', 'custom'))}: ")
            raise ParamsError(f"{where}: {reason}") from None
