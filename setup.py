"""The compiled extensions, one per generated model, `quadgen._ext_<model>`, built from the
generated C in generated/ (see README) and the extension's C the same for every model
(src/quadgen/ext/): what each is compiled from, and how, is quadgen.ext_build's one list, which
`quadgen build` of a user's models and the Makefile's sanitizer build read too.

MODELS, extension_sources(model), EXTENSION_INCLUDE_DIRS and EXTENSION_MACROS are that list for
the checkout, which the Makefile's asan-test and the tests read. Everything else about the package
is in pyproject.toml.
"""

import importlib.util

# Read as a file, not imported as quadgen.ext_build: the package need not import where it builds.
_spec = importlib.util.spec_from_file_location("quadgen_ext_build", "src/quadgen/ext_build.py")
ext_build = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ext_build)

TREE, EXT = "generated", "src/quadgen/ext"
# Every model generated/ holds: each has its extension module.
MODELS = ext_build.models(TREE)
EXTENSION_INCLUDE_DIRS = ext_build.include_dirs(TREE, EXT)
EXTENSION_MACROS = ext_build.MACROS
XLA_INCLUDE = ext_build.XLA_INCLUDE


def extension_sources(model: str) -> list[str]:
    return ext_build.sources(TREE, model, EXT)


if __name__ == "__main__":
    import copy
    import os
    import sys

    from setuptools import setup
    from setuptools.command.build_ext import build_ext

    class SideBySide(build_ext):
        """The models' extensions compiled at once, as many as there are cores, each in a build
        folder of its own: they share the extension's C, whose objects two compilers at once would
        write over each other."""

        def finalize_options(self):
            super().finalize_options()
            self.parallel = self.parallel or os.cpu_count() or 1

        def build_extension(self, ext):
            own = copy.copy(self)
            own.build_temp = os.path.join(self.build_temp, ext.name)
            build_ext.build_extension(own, ext)

    # An editable install (`pip install -e .`) compiles nothing: pip builds it in an isolated
    # environment without jaxlib, whose extensions, copied into src/quadgen/, would lack the XLA
    # handlers. `quadgen build` compiles them there, with the environment's own Python (the
    # Makefile runs it right after).
    editable = "editable_wheel" in sys.argv[1:]
    setup(ext_modules=[] if editable else [ext_build.extension(TREE, model, f"quadgen._ext_{model}", EXT)
                                           for model in MODELS],
          cmdclass={"build_ext": SideBySide})
