"""quadgen: quadrotor dynamics derived with SymPy from the course notes, and code generated from it.

    import quadgen
    model = quadgen.load()                       # or load("numpy"), load("casadi")
    p = quadgen.Params.preset("crazyflie")
    xdot = model.f(x, u, p)
"""

from quadgen.errors import InfeasibleRotorCommand, ParamsError, SingularStateError
from quadgen.params import Params

__all__ = ["Dynamics", "InfeasibleRotorCommand", "Params", "ParamsError", "SingularStateError", "load"]


def __getattr__(name: str):
    # The runtime API reads the generated model when it is imported: not before it is needed, so
    # that `quadgen generate` runs where nothing is generated yet.
    if name in ("Dynamics", "load"):
        from quadgen import runtime

        return getattr(runtime, name)
    raise AttributeError(f"module 'quadgen' has no attribute {name!r}")
