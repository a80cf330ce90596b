"""Parameter sets p = (m, g, l, k_f, k_m, J1, J2, J3): presets with sources, TOML files, validation.

The order is the notes'. Every generated function takes p at run time; a `Params` converts to the
(8,) float64 array they take (`np.asarray(params)` or `params.array`). The rotor-speed range is
kept beside p, for sliders and clipping; it is not an input of the model.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

import numpy as np

from quadgen.backends import BOUNDS, inadmissible, metadata
from quadgen.errors import ParamsError
from quadgen.presets import names as preset_names
from quadgen.presets import table as preset_table
from quadgen.userfiles import printable, read_toml, shown

# The parameters, their units and what each admits, as the model says (its generated metadata).
RULES = metadata().PARAMETER_RULES
NAMES = tuple(name for name, _, _ in RULES)
UNITS = {name: unit for name, unit, _ in RULES}
STANDARD_GRAVITY = 9.80665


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


def check_values(values, where: str = "p") -> None:
    """Every parameter physically valid, by what the model says each admits (the backends' rule):
    finite, and positive or ≥ 0 (g may be 0: free fall in orbit)."""
    hit = inadmissible(np.array([values], dtype=np.float64), RULES)
    if hit is not None:
        name, unit, admits = RULES[hit[1]]
        value = float(values[hit[1]])
        if not math.isfinite(value):
            raise ParamsError(f"{where}: {name} must be finite, got {value}")
        raise ParamsError(f"{where}: {name} must be {BOUNDS[admits]} ({unit}), got {value}")


@dataclasses.dataclass(frozen=True, kw_only=True)
class Params:
    """One vehicle's parameters in SI units, in the notes' order, with where they come from and
    the airframe they belong to ("" for any: a model of another airframe refuses the others).

    Keyword-only, so that no one passes (m, g, l, …) positionally in the wrong order.
    """

    m: float
    g: float = STANDARD_GRAVITY
    l: float
    k_f: float
    k_m: float
    J1: float
    J2: float
    J3: float
    sigma_min: float = 0.0
    sigma_max: float = math.inf
    name: str = "custom"
    source: str = ""
    airframe: str = ""

    def __post_init__(self) -> None:
        for field in ("name", "source", "airframe"):
            value = getattr(self, field)
            if not isinstance(value, str):
                raise TypeError(f"Params: {field} must be a str, got {type(value).__name__} {shown(value)}")
        where = f"Params {shown(self.name)}"
        for field in (*NAMES, "sigma_min", "sigma_max"):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise ParamsError(f"{where}: {field} must be a number, got {type(value).__name__} {shown(value)}")
            object.__setattr__(self, field, _float(value, f"{where}: {field} must be finite"))
        check_values([getattr(self, n) for n in NAMES], where)
        if not 0 <= self.sigma_min < self.sigma_max:
            raise ParamsError(f"{where}: need 0 ≤ sigma_min < sigma_max, got [{self.sigma_min}, {self.sigma_max}]")
        # Memory no one can write: NumPy refuses to set the writeable flag of an array over bytes.
        values = np.array([getattr(self, n) for n in NAMES], dtype=np.float64).tobytes()
        object.__setattr__(self, "_array", np.frombuffer(values, dtype=np.float64))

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
        return functools.partial(type(self), **{f.name: getattr(self, f.name) for f in dataclasses.fields(self)}), ()

    def __copy__(self) -> "Params":
        return self

    def __deepcopy__(self, memo) -> "Params":
        return self

    def replace(self, **changes) -> "Params":
        return dataclasses.replace(self, **changes)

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
        """Read a parameter file: `[params]` with all of m, g, l, k_f, k_m, J1, J2, J3 (numbers, SI
        units), optional `[rotor_speed]` min and max in rad/s, optional `name`, `source` and `airframe`."""
        return cls._from_table(read_toml(path, ParamsError), printable(path))

    @classmethod
    def _from_table(cls, data: dict, where: str) -> "Params":
        unknown = set(data) - {"name", "source", "airframe", "params", "rotor_speed"}
        if unknown:
            raise ParamsError(f"{where}: unknown key {shown(sorted(unknown)[0])} "
                              "(expected name, source, airframe, [params], [rotor_speed])")
        table = data.get("params")
        if not isinstance(table, dict):
            raise ParamsError(f"{where}: missing table [params] with {', '.join(NAMES)}")
        extra, missing = set(table) - set(NAMES), [n for n in NAMES if n not in table]
        if extra:
            raise ParamsError(f"{where}: unknown key {shown('params.' + sorted(extra)[0])} (expected {', '.join(NAMES)})")
        if missing:
            raise ParamsError(f"{where}: missing key 'params.{missing[0]}' ({UNITS[missing[0]]})")
        values = {n: finite_number(table[n], f"{where}: key 'params.{n}'") for n in NAMES}
        speeds = data.get("rotor_speed", {})
        if not isinstance(speeds, dict) or set(speeds) - {"min", "max"}:
            raise ParamsError(f"{where}: [rotor_speed] takes min and max (rad/s) only")
        for key, field in (("min", "sigma_min"), ("max", "sigma_max")):
            if key in speeds:
                values[field] = finite_number(speeds[key], f"{where}: key 'rotor_speed.{key}'")
        for key in ("name", "source", "airframe"):
            if key in data:
                if not isinstance(data[key], str):
                    raise ParamsError(f"{where}: key {key!r}: expected a string")
                values[key] = data[key]
        try:
            return cls(**values)
        except ParamsError as error:
            reason = str(error).removeprefix(f"Params {shown(values.get('name', cls.name))}: ")
            raise ParamsError(f"{where}: {reason}") from None
