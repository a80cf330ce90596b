"""quadgen: quadrotor dynamics derived with SymPy from the course notes, and code generated from it.

    import quadgen
    model, p = quadgen.vehicle("crazyflie")      # the preset and its airframe's model (x)
    model = quadgen.load(airframe="plus")        # or load("numpy"), load("casadi"), load("jax")
    xdot = model.f(x, u, p)
"""

from quadgen.errors import InfeasibleRotorCommand, ParamsError, SingularStateError
from quadgen.params import Params

__all__ = ["Dynamics", "InfeasibleRotorCommand", "Params", "ParamsError", "SingularStateError", "airframes", "load",
           "vehicle"]


def __getattr__(name: str):
    # The runtime API reads the generated model when it is imported: not before it is needed, so
    # that `quadgen generate` runs where nothing is generated yet.
    if name in ("Dynamics", "airframes", "load", "vehicle"):
        from quadgen import runtime

        return getattr(runtime, name)
    raise AttributeError(f"module 'quadgen' has no attribute {name!r}")
