"""The compiled extension `quadgen._ext`, built from the generated C in generated/ (see README):
the C library, the extension's module and kernels, and the extension's code that is the same for
every model (src/quadgen/ext/). No -march flag: the kernels carry clones for x86-64-v4, v3 and the
baseline, chosen at run time, so the wheel runs on any x86-64.

EXTENSION_SOURCES and EXTENSION_INCLUDE_DIRS are the one list of what the extension is compiled
from, which the Makefile's asan-test and the tests read too. Everything else about the package is
in pyproject.toml.
"""

from glob import glob

EXTENSION_SOURCES = [
    "generated/extension/module.c",
    *sorted(glob("src/quadgen/ext/*.c")),
    *sorted(glob("generated/c/*.c")),
]
EXTENSION_INCLUDE_DIRS = ["generated/c", "src/quadgen/ext"]
EXTENSION_HEADERS = [
    "generated/extension/kernels.h",
    *sorted(glob("src/quadgen/ext/*.h")),
    *sorted(glob("generated/c/*.h")),
]

if __name__ == "__main__":
    import numpy
    from setuptools import Extension, setup

    setup(
        ext_modules=[
            Extension(
                "quadgen._ext",
                sources=EXTENSION_SOURCES,
                include_dirs=[*EXTENSION_INCLUDE_DIRS, numpy.get_include()],
                depends=EXTENSION_HEADERS,
                # No FP contraction: the kernels' instruction-set clones then give the same bits.
                # Hidden symbols (PyInit__ext alone is exported): calls between the extension's
                # files are direct, not through the PLT, and may be inlined.
                extra_compile_args=["-O3", "-std=c99", "-ffp-contract=off", "-pthread", "-fvisibility=hidden"],
                extra_link_args=["-pthread"],
            )
        ]
    )
