"""SciPy, for the parts of quadgen.control that need it, with one line saying how to get it."""

from importlib import import_module

REMEDY = "pip install 'quadgen[control]'"


def linalg(what: str):
    """scipy.linalg, or a ModuleNotFoundError saying that `what` needs the control extra."""
    try:
        return import_module("scipy.linalg")
    except ModuleNotFoundError as error:
        raise ModuleNotFoundError(f"{what} needs SciPy: {REMEDY}", name=error.name) from None
