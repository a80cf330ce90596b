"""What a model's extension `_ext_<model>` is compiled from, and how: the one list that setup.py
(the checkout's models, into the package or a wheel), `quadgen build` of a user's models
(quadgen.user_models) and the Makefile's sanitizer build all read.

An extension is built from a generated tree (generated/ in a checkout; a user's models folder):
the model's C library (<tree>/c/<model>.c, which includes the RK4 algorithms the same for every
model, <tree>/c/quadgen_rk4.h), its module and kernels (<tree>/extension/<model>.c,
<model>.kernels.h), and the extension's C that is the same for every model (quadgen/ext/, shipped
in the wheel so that a user's model builds from it). No -march flag: the kernels carry clones for
x86-64-v4, v3 and the baseline, chosen at run time, so an extension runs on any x86-64.

Where jaxlib is installed in the building Python, its XLA FFI header compiles the kernels' XLA
handlers in too (quadgen/ext/xla.c), which the jax backend calls on CPU; without it the
extension is the same but for an empty XLA_HANDLERS.

`python -m quadgen.ext_build TREE LIB MODEL [MACRO ...]` compiles one model of TREE into
LIB/_ext_<MODEL> (setuptools' build_ext; a process per model, so that models build side by side),
again whenever a source, a header or how it is compiled changed: the flags and macros (so whether
jaxlib's header is there) are a file of the build's own that the extension depends on. A
checkout's extensions are built so, in build/extensions/, and then copied into src/quadgen/
(`install`): no other build's file (pip's wheel builds write build/lib.*) is ever copied in.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import shutil
import sys
import sysconfig
from pathlib import Path

# The extension's C the same for every model, beside this file (src/quadgen/ext in a checkout).
EXT = Path(__file__).resolve().with_name("ext")
# No FP contraction: the kernels' instruction-set clones then give the same bits. Hidden symbols
# (PyInit__ext_<model> alone is exported): calls between the extension's files are direct, not
# through the PLT, and may be inlined. -g0 undoes Python's -g: the debug information of the
# kernels' clones is a quarter of the compile (the sanitizer build has its own). Scheduling before
# register allocation, with an eye on register pressure: a tile's sines and cosines are long
# chains of dependent operations, and interleaving the independent ones took a step 17 % less
# time on AVX2, 14 % on AVX-512 (docs/performance.md); it moves instructions, not arithmetic.
COMPILE_ARGS = ["-O3", "-std=c99", "-ffp-contract=off", "-fschedule-insns", "-fsched-pressure", "-pthread",
                "-fvisibility=hidden", "-g0"]
LINK_ARGS = ["-pthread"]
# How this Python names an extension module's file (.cpython-311-x86_64-linux-gnu.so); read once,
# here: sysconfig's first reading is not safe from threads at once (`quadgen build`'s).
SUFFIX = sysconfig.get_config_var("EXT_SUFFIX")
# One model's extension from scratch, in seconds of one idle core (gcc 12: 16 to 21 for the built-in
# models, almost all of it the kernels' three instruction-set clones: docs/performance.md).
SECONDS_PER_MODEL = 19


def estimate(count: int, at_once: int) -> str:
    """What building `count` models from scratch, `at_once` at a time, takes, as the progress line
    says it."""
    cores = f"{at_once} idle cores" if at_once > 1 else "an idle core"
    return f"about {SECONDS_PER_MODEL * math.ceil(count / at_once)} s from scratch on {cores}"


def xla_include_dir() -> str | None:
    """jaxlib's folder of headers (as jax.ffi.include_dir(), without importing JAX), if it has the
    FFI's C API."""
    spec = importlib.util.find_spec("jaxlib")
    if spec is None or not spec.submodule_search_locations:
        return None
    include = Path(next(iter(spec.submodule_search_locations))) / "include"
    return str(include) if (include / "xla/ffi/api/c_api.h").is_file() else None


XLA_INCLUDE = xla_include_dir()
MACROS: list[tuple[str, str]] = [] if XLA_INCLUDE is None else [("QG_XLA_FFI", "1")]


def models(tree: str | Path) -> list[str]:
    """The models whose extension `tree` holds the sources of, sorted."""
    return sorted(path.stem for path in Path(tree, "extension").glob("*.c"))


def include_dirs(tree: str | Path, ext: str | Path = EXT) -> list[str]:
    return [f"{tree}/c", f"{tree}/extension", str(ext), *([XLA_INCLUDE] if XLA_INCLUDE else [])]


def sources(tree: str | Path, model: str, ext: str | Path = EXT) -> list[str]:
    return [f"{tree}/extension/{model}.c", *sorted(str(p) for p in Path(ext).glob("*.c")), f"{tree}/c/{model}.c"]


def headers(tree: str | Path, model: str, ext: str | Path = EXT) -> list[str]:
    return [f"{tree}/extension/{model}.kernels.h", *sorted(str(p) for p in Path(ext).glob("*.h")),
            f"{tree}/c/{model}.h", f"{tree}/c/quadgen_rk4.h",
            *([f"{XLA_INCLUDE}/xla/ffi/api/c_api.h"] if XLA_INCLUDE else [])]


def extension(tree: str | Path, model: str, name: str, ext: str | Path = EXT, macros: tuple[str, ...] = (),
              depends: tuple[str, ...] = ()):
    """The setuptools Extension `name` of `model` from `tree`; `macros`: more to define (the
    benchmark's one-clone builds); `depends`: more files whose change rebuilds it."""
    import numpy
    from setuptools import Extension

    return Extension(name, sources=sources(tree, model, ext), include_dirs=[*include_dirs(tree, ext), numpy.get_include()],
                     define_macros=[*MACROS, *((macro, "1") for macro in macros)],
                     depends=[*headers(tree, model, ext), *depends], extra_compile_args=COMPILE_ARGS,
                     extra_link_args=LINK_ARGS)


def flags_file(folder: Path, macros: tuple[str, ...]) -> str:
    """A file in `folder` that says how the extension is compiled, rewritten only when that
    changed, so that its time is when it last changed: setuptools compares only files' times, and
    an extension built before jaxlib was installed would otherwise stay without its XLA handlers."""
    path = folder / "compile-flags.json"
    flags = json.dumps({"compile": COMPILE_ARGS, "link": LINK_ARGS, "macros": [*MACROS, *macros],
                        "xla_include": XLA_INCLUDE}, indent=1)
    if not path.is_file() or path.read_text() != flags:
        folder.mkdir(parents=True, exist_ok=True)
        path.write_text(flags)
    return str(path)


def main(tree: str, lib: str, model: str, *macros: str) -> None:
    """Compile `model` of `tree` into `lib`/_ext_<model> (skipped when up to date), with `macros`
    defined; its objects go to `lib`/../build/<model>."""
    from setuptools import setup

    temp = Path(lib).parent / "build" / model
    setup(name=f"quadgen-{model}", ext_modules=[extension(tree, model, f"_ext_{model}", macros=macros,
                                                          depends=(flags_file(temp, macros),))],
          script_args=["--quiet", "build_ext", f"--build-lib={lib}", f"--build-temp={temp}"])


def module_file(lib: str | Path, model: str) -> Path:
    """The extension module of `model` in `lib` (_ext_plus.cpython-311-…so)."""
    return Path(lib, f"_ext_{model}{SUFFIX}")


def install(lib: str | Path, package: str | Path, model: str) -> None:
    """Put the module `main` built into `lib` into `package` (a checkout's src/quadgen) unless it is
    there already: a new file renamed over the old one, so that a process that has the old one
    loaded keeps reading it whole."""
    built, installed = module_file(lib, model), module_file(package, model)
    if installed.is_file() and installed.read_bytes() == built.read_bytes():
        return
    partial = installed.with_name(f".{installed.name}.partial")
    shutil.copy(built, partial)
    os.replace(partial, installed)


if __name__ == "__main__":
    main(*sys.argv[1:])
