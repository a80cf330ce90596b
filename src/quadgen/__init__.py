"""quadgen: quadrotor dynamics derived with SymPy from the course notes, and code generated from it.

    import quadgen
    model, p = quadgen.vehicle("crazyflie")      # the preset and its airframe's model (x)
    model = quadgen.load(airframe="plus")        # or load("numpy"), load("casadi"), load("jax")
    xdot = model.f(x, u, p)
"""

from quadgen.errors import InfeasibleRotorCommand, ParamsError, SingularStateError

__all__ = ["Dynamics", "InfeasibleRotorCommand", "Params", "ParamsError", "SingularStateError", "airframes", "load",
           "vehicle"]


def __getattr__(name: str):
    # The runtime API reads the generated model when it is imported: not before it is needed, so
    # that `quadgen generate` runs where nothing is generated yet. Params (NumPy) is imported when
    # first asked for too, so that the command's entry point takes Ctrl-C in hand before NumPy
    # loads (quadgen.cli_entry).
    if name == "Params":
        from quadgen.params import Params

        return Params
    if name in ("Dynamics", "airframes", "load", "vehicle"):
        from quadgen import runtime

        return getattr(runtime, name)
    raise AttributeError(f"module 'quadgen' has no attribute {name!r}")
