"""The compiled extensions, one per generated model, `quadgen._ext_<model>`, built from the
generated C in generated/ (see README): the model's C library (generated/c/<model>.c, which includes
the RK4 algorithms the same for every model, generated/c/quadgen_rk4.h), its module
and kernels (generated/extension/<model>.c, <model>.kernels.h), and the extension's code that is
the same for every model (src/quadgen/ext/). No -march flag: the kernels carry clones for
x86-64-v4, v3 and the baseline, chosen at run time, so the wheel runs on any x86-64.

MODELS, extension_sources(model), EXTENSION_INCLUDE_DIRS and EXTENSION_MACROS are the one list of
what each extension is compiled from, which the Makefile's asan-test and the tests read too.
Everything else about the package is in pyproject.toml.

Where jaxlib is installed in the building Python, its XLA FFI header compiles the kernels' XLA
handlers in too (src/quadgen/ext/xla.c), which the jax backend calls on CPU; without it the
extension is the same but for an empty XLA_HANDLERS.
"""

import importlib.util
from glob import glob
from pathlib import Path

# Every model generated/ holds: each has its extension module.
MODELS = sorted(Path(path).stem for path in glob("generated/extension/*.c"))
SHARED_SOURCES = sorted(glob("src/quadgen/ext/*.c"))
EXTENSION_INCLUDE_DIRS = ["generated/c", "generated/extension", "src/quadgen/ext"]
EXTENSION_MACROS: list[tuple[str, str]] = []


def xla_include_dir() -> str | None:
    """jaxlib's folder of headers (as jax.ffi.include_dir(), without importing JAX), if it has the
    FFI's C API."""
    spec = importlib.util.find_spec("jaxlib")
    if spec is None or not spec.submodule_search_locations:
        return None
    include = Path(next(iter(spec.submodule_search_locations))) / "include"
    return str(include) if (include / "xla/ffi/api/c_api.h").is_file() else None


if (XLA_INCLUDE := xla_include_dir()) is not None:
    EXTENSION_INCLUDE_DIRS.append(XLA_INCLUDE)
    EXTENSION_MACROS.append(("QG_XLA_FFI", "1"))


def extension_sources(model: str) -> list[str]:
    return [f"generated/extension/{model}.c", *SHARED_SOURCES, f"generated/c/{model}.c"]


def extension_headers(model: str) -> list[str]:
    return [f"generated/extension/{model}.kernels.h", *sorted(glob("src/quadgen/ext/*.h")), f"generated/c/{model}.h",
            "generated/c/quadgen_rk4.h"]


if __name__ == "__main__":
    import os

    import numpy
    from setuptools import Extension, setup

    # The Makefile's editable install sets it: `quadgen build` compiles the extensions right after,
    # in place, once (an editable build would compile them in a folder of its own, then again).
    skip = os.environ.get("QUADGEN_SKIP_EXTENSIONS") == "1"
    # `quadgen build` compiles each model in a process of its own, with a build folder of its own:
    # the models share source files, whose objects two builds at once would write over each other.
    only = os.environ.get("QUADGEN_BUILD_MODEL")
    setup(
        ext_modules=[] if skip else [
            Extension(
                f"quadgen._ext_{model}",
                sources=extension_sources(model),
                include_dirs=[*EXTENSION_INCLUDE_DIRS, numpy.get_include()],
                define_macros=EXTENSION_MACROS,
                depends=extension_headers(model),
                # No FP contraction: the kernels' instruction-set clones then give the same bits.
                # Hidden symbols (PyInit__ext_<model> alone is exported): calls between the
                # extension's files are direct, not through the PLT, and may be inlined.
                extra_compile_args=["-O3", "-std=c99", "-ffp-contract=off", "-pthread", "-fvisibility=hidden"],
                extra_link_args=["-pthread"],
            )
            for model in MODELS if only in (None, model)
        ]
    )
