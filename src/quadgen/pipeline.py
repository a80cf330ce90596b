"""The toolchain as functions: derive → check → generate → build, each step importable.

    from quadgen import pipeline
    derived = pipeline.derive()                   # one Model per built-in airframe (the notes' first)
    checked = pipeline.check(derived)             # against the notes and the model's own identities
    changed = pipeline.generate(checked, "generated")   # every target, written atomically
    pipeline.build()                              # the extensions, compiled in place

The check comes before any target is generated: a model that disagrees with the notes never
reaches a printer, and nothing is written unless every model passed. The model and the reference
are parameters ("module:function", and a module with `claims(model)` and `errata()`, optionally
`latex_pieces()` to parse ahead), so another vehicle's derivation goes through the same steps.
Each step can report its lines with their times to `progress` (the CLI prints them); a problem
the user can fix is a `PipelineError`, one line; a disagreement with the notes is the check's
`CheckFailed`, naming each equation.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import inspect
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Sequence

from quadgen.codegen import TARGETS
from quadgen.packaged import module_name

DEFAULT_MODEL = "derivation.quadrotor:derive"
DEFAULT_NOTES = "derivation.notes"
DEFAULT_IDENTITIES = "derivation.identities"
# What deriving and generating import beyond the runtime: the `generate` extra.
GENERATE_EXTRA = ("sympy", "jinja2", "antlr4")
# The checkout this package runs from (setup.py beside src/), where `build` compiles, and the
# folder of the checkout's build that its extensions are compiled into, then copied from.
CHECKOUT = Path(__file__).resolve().parents[2]
IN_PLACE_LIB = "build/extensions/lib"

Progress = Callable[[str], None] | None


class PipelineError(Exception):
    """A problem the user can fix, as one line; `code` is the exit status the CLI gives it."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class Derived:
    """What `derive` made: the models in order, and where one could not be derived, why (a
    `quadgen.model.DerivationFailed` carries the results before the step that failed; any other
    error is kept as it was raised), which `check` reports after the models before it, so that
    the first disagreement with the notes is named first. `spec`: the "module:function" that
    derived them."""

    spec: str
    models: tuple = ()
    failure: Exception | None = None


@dataclass(frozen=True)
class Checked:
    """Models that passed the check: each with its verdicts, and the notes' errata (the report
    shows both)."""

    models: tuple
    verdicts: dict = field(default_factory=dict)
    errata: tuple = ()

    @property
    def names(self) -> list[str]:
        return [model.name for model in self.models]


@contextmanager
def _step(progress: Progress, label: str) -> Iterator[None]:
    start = time.perf_counter()
    yield
    if progress is not None:
        progress(f"{label:<34} {time.perf_counter() - start:6.2f} s")


def require_generate_extra(command: str) -> None:
    """Say in one line what to install when the generation tools are missing (a wheel install)."""
    for module in GENERATE_EXTRA:  # found, not imported: a run served from the cache needs no SymPy
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            raise PipelineError(f"{command} needs the generate extra ({module} is missing): "
                                "pip install 'quadgen[generate]' (in a checkout: '.[generate]'; else its wheel's file)")


def imported(module: str, option: str):
    """`module`, imported from the working folder too (a derivation lives in the user's checkout,
    beside src/); a missing one is a PipelineError naming the option that names it."""
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    module = module_name(module)
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as error:
        if error.name is None or not module.startswith(error.name):
            raise
        raise PipelineError(f"no module {module!r} here ({option}): pass {option} MODULE, importable from "
                            "this folder") from None


def model_builders(spec: str, airframe_files: Sequence[str] | None = None) -> list:
    """(airframe, call) for each Model the `module:function` builds, each call made when its turn
    comes: one per airframe when it takes one (the built-in airframes, the notes' own first, or
    the airframe files given), else one, with no airframe."""
    from quadgen import airframe as airframes

    module, _, function = spec.partition(":")
    if not module or not function:
        raise PipelineError(f"--model must be module:function, got {spec!r}")
    build = getattr(imported(module, "--model"), function, None)
    if build is None:
        raise PipelineError(f"--model: {module} has no function {function!r}")
    if not inspect.signature(build).parameters:
        if airframe_files:
            raise PipelineError(f"--airframe: {spec} takes no airframe (it builds one model)")
        return [(None, build)]
    try:
        chosen = [airframes.from_toml(path) for path in airframe_files] if airframe_files else [
            airframes.builtin(name) for name in sorted(airframes.names(), key=lambda n: (n != airframes.NOTES_LAYOUT, n))]
    except airframes.AirframeError as error:
        raise PipelineError(str(error)) from None
    if airframe_files:
        taken = [a.name for a in chosen if a.name in airframes.names()]
        if taken:
            raise PipelineError(f"--airframe: the name {taken[0]!r} is a built-in airframe's; give your airframe another name")
    names = [a.name for a in chosen]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise PipelineError(f"--airframe: two airframes named {twice[0]!r}")
    for i, name in enumerate(names):
        for others, whose in ((airframes.names(), "a built-in airframe"), (names[:i], "another airframe given")):
            if twin := airframes.case_twin(name, others):
                raise PipelineError(f"--airframe: {airframes.case_clash(name, twin, whose)}")
    return [(a, functools.partial(build, a)) for a in chosen]


def read_notes(notes: str = DEFAULT_NOTES):
    """The reference module `notes`, its LaTeX parsed meanwhile in a second process (into the parse
    cache), so that `check` finds it parsed: call before `derive`, pass to `check`."""
    from quadgen.latex import read_ahead

    module = imported(notes, "--notes")
    wait = read_ahead(module.latex_pieces() if hasattr(module, "latex_pieces") else [])
    return _Notes(notes, module, wait)


@dataclass(frozen=True)
class _Notes:
    spec: str
    module: object
    wait: Callable[[], None]


def derive(model: str = DEFAULT_MODEL, airframes: Sequence[str] | None = None, progress: Progress = None) -> Derived:
    """Derive each model: one per airframe (`airframes`, paths of airframe files; the built-in ones
    by default), in turn, up to the first that cannot be derived (why, kept for `check`: a wrong
    line can break one airframe's algebra, a mismatched shape say, where it only changes
    another's results, which the notes' check then names)."""
    from quadgen.model import Model

    models = []
    for airframe, build in model_builders(model, airframes):
        try:
            with _step(progress, f"{airframe.name}: derive" if airframe else f"derive ({model})"):
                made = build()
        except Exception as failure:  # noqa: BLE001 - reported by `check`, after the models before it
            return Derived(model, tuple(models), failure)
        if not isinstance(made, Model):
            raise PipelineError(f"{model} returned {type(made).__name__}, not a quadgen.Model")
        models.append(made)
    return Derived(model, tuple(models))


def check(derived: Derived, notes=DEFAULT_NOTES, identities: str | None = DEFAULT_IDENTITIES,
          progress: Progress = None) -> Checked:
    """Compare each derived model with the notes (a module name, or what `read_notes` started) and
    with the model's own identities, in turn; raise `CheckFailed` at the first model that
    disagrees, naming each equation (for a derivation that stopped, the results it reached and the
    step that failed). A name no target can print is a PipelineError."""
    from quadgen.check import require, require_partial
    from quadgen.codegen import safe_names
    from quadgen.model import DerivationFailed

    reference = notes if isinstance(notes, _Notes) else read_notes(notes)
    checks = imported(identities, "--identities") if identities else None

    def notes_claims(model):
        with _step(progress, f"read the notes ({reference.spec})"):
            reference.wait()
            try:
                return reference.module.claims(model)
            except ValueError as error:  # LaTeX that does not parse, or a model the notes do not describe
                raise PipelineError(f"cannot compare {derived.spec} with {reference.spec}: {error}", 1) from None

    verdicts = {}
    for model in derived.models:
        try:
            safe_names.validate(model)
        except safe_names.InvalidModel as error:
            raise PipelineError(str(error)) from None
        claims = notes_claims(model) + (checks.claims(model) if checks else [])
        with _step(progress, f"{model.name}: check {len(claims)} claims"):
            verdicts[model.name] = require(model, claims)
    if isinstance(derived.failure, DerivationFailed):
        require_partial(derived.failure, notes_claims(derived.failure))
    if derived.failure is not None:
        raise derived.failure
    return Checked(derived.models, verdicts, tuple(reference.module.errata()))


def files(checked: Checked, targets: Sequence[str] = (*TARGETS, "report"), tree_models=(),
          progress: Progress = None) -> dict[str, str]:
    """Every file of `targets` for the checked models, in memory: {path under generated/: text}.
    `tree_models`: the models already in the tree, which the explorer's page lists too."""
    from quadgen import codegen, explorer_tables
    from quadgen.codegen import explorer
    from quadgen.report import report

    out: dict[str, str] = {}
    for model in checked.models:
        if set(targets) & set(TARGETS):
            with _step(progress, f"{model.name}: common-subexpressions"):
                code = codegen.straight_lines(model)
        for target in TARGETS:
            if target in targets:
                with _step(progress, f"{model.name}: generate {target}"):
                    out.update(codegen.files(target, model, code))
        if "report" in targets:
            with _step(progress, f"{model.name}: render the report"):
                out[f"report/{model.name}.md"] = report(model, checked.verdicts[model.name], checked.errata)
    if "explorer" in targets and checked.models:
        first = checked.models[0]
        kinds = {name: kind for model in checked.models for name, kind in model.kinds.items()}
        errors = tuple(dict.fromkeys(name for model in checked.models for name in model.error))
        out.update(explorer.shared_files(sorted({*checked.names, *tree_models}), first.names("p"), first.source,
                                         explorer_tables.preset_table(first.names("p"),
                                                                      {m.name: m.names("p") for m in checked.models}),
                                         explorer_tables.bryson_table(kinds, errors)))
    return out


def write(out: str | Path, generated: dict[str, str], targets: Sequence[str], models: Sequence[str],
          progress: Progress = None) -> list[str]:
    """Make the folders of `targets` under `out` hold `generated`, atomically (`quadgen.files`):
    only files generation wrote are replaced, and a failure leaves the tree as it was. Returns
    the paths that changed."""
    from quadgen import airframe as airframes
    from quadgen.files import TreeError, write_tree

    present = tree_models(out)
    for name in models:
        if twin := airframes.case_twin(name, present):
            raise PipelineError(f"{out}: {airframes.case_clash(name, twin, f'a model already in {out}')}")
    try:
        with _step(progress, f"write {len(generated)} files to {out}"):
            return write_tree(Path(out), generated, replaced=targets, say=progress or _silent, models=models)
    except TreeError as error:
        raise refused(error) from None


def generate(checked: Checked, out: str | Path = "generated", targets: Sequence[str] = (*TARGETS, "report"),
             progress: Progress = None) -> list[str]:
    """The checked models' files of `targets`, written into `out` (see `write`); the models the
    tree holds already and these do not make are kept. Returns the paths that changed."""
    made = files(checked, targets, tree_models(out), progress)
    return write(out, made, targets, checked.names, progress)


@dataclass(frozen=True)
class Run:
    """What `generate_checked` did: the paths that changed, how many files the targets hold, the
    models made, and whether they came from the cache of an earlier run."""

    changed: list
    count: int
    names: list
    cached: bool


def generate_checked(out: str | Path = "generated", targets: Sequence[str] = (*TARGETS, "report"),
                     model: str = DEFAULT_MODEL, notes: str = DEFAULT_NOTES, identities: str | None = DEFAULT_IDENTITIES,
                     airframes: Sequence[str] | None = None, fresh: bool = False, progress: Progress = None,
                     beside: Sequence[str] = ()) -> Run:
    """`quadgen generate`: derive, check and generate into `out`, the notes read meanwhile; a run
    whose every input is that of a run that passed before takes that run's files from the cache
    (`quadgen.derived_cache`) and derives nothing, unless `fresh`. `beside`: models the explorer's
    page lists too, whose scripts are elsewhere (the built-in ones, for a user's models folder)."""
    from quadgen import derived_cache
    from quadgen.files import TreeError, folder

    try:
        folder(Path(out))  # a file or a device at `out` is refused before the derivation, untouched
    except TreeError as error:
        raise refused(error) from None
    present = tree_models(out) | set(beside)
    key = None if fresh else derived_cache.run_key(model, notes, identities, targets, airframes, present)
    cached = derived_cache.load(key) if key else None
    if cached:
        made, names = cached
        if progress is not None:
            progress(f"derived, checked and generated before from the same inputs ({derived_cache.FOLDER}/; "
                     "--fresh derives again)")
    else:
        reference = read_notes(notes)
        checked = check(derive(model, airframes, progress), reference, identities, progress)
        made, names = files(checked, targets, present, progress), checked.names
        if key:
            derived_cache.store(key, made, names)
    return Run(write(out, made, targets, names, progress), len(made), names, bool(cached))


def tree_models(out: str | Path) -> set[str]:
    """The models the tree at `out` holds already (none where it holds no manifest yet)."""
    from quadgen.files import TreeError, recorded_models

    try:
        return recorded_models(Path(out))
    except (TreeError, OSError):
        return set()  # the write or the check names the problem with the tree


def stale(expected: dict[str, str], out: str | Path, names: Sequence[str], progress: Progress = None) -> tuple[list[str], set[str]]:
    """What in `out` is not what the derivation generates: (problems, one line each; the models
    the tree holds that these `names` are not, left unchecked). Read under the lock `write`
    writes under."""
    from quadgen.files import TreeError, folder, locked, model_of, models_in, read_tree, verify

    try:
        out = folder(Path(out))
        with locked(out, exclusive=False, say=progress or _silent):
            problems = verify(out)
            present = read_tree(out)
    except (TreeError, OSError) as error:
        raise refused(error) from None
    others = models_in(present) - set(names)
    edited = {problem.split(":")[0] for problem in problems}
    for path in sorted(set(expected) | set(present)):
        if path not in expected and model_of(path) in others:
            continue
        if expected.get(path, "").encode() != present.get(path) and str(out / path) not in edited:
            problems.append(f"{out / path}: stale, not what the derivation generates now (run `make generate`)")
    return problems, others


def build(root: str | Path = CHECKOUT, models: str | Path | None = None, progress: Progress = None) -> list[tuple[str, str]]:
    """Compile the extensions, only those whose sources or flags changed: in a checkout (`root`),
    each quadgen._ext_<model> from its generated/, in the checkout's build/extensions/, then
    copied into src/quadgen/; and each model of the user's models folder `models`
    (quadgen.user_models) into its lib/. Returns (model, compiler output) for each that failed."""
    from quadgen import ext_build, user_models

    root = Path(root)
    # (model, the folder it is built in, its generated tree and lib there, the package folder the
    # module is copied into or None)
    jobs = []
    if (root / "setup.py").is_file():
        # Built in a folder no other build writes, then copied in: pip's builds of a wheel (which
        # has no jaxlib in its isolated environment) write build/lib.*, whose modules
        # `setup.py build_ext --inplace` would copy into the package as they are.
        jobs += [(model, root, "generated", IN_PLACE_LIB, root / "src" / "quadgen")
                 for model in ext_build.models(root / "generated")]
    if models is not None and (users := ext_build.models(models)):
        jobs += [(model, Path(models), ".", user_models.LIB, None) for model in users]
    if not jobs:
        raise PipelineError(f"nothing to build: an installed quadgen has its extensions built, and {models} holds no "
                            "model of yours (quadgen generate --airframe FILE makes one)")
    # As many at once as there are cores, the largest kernels first: each line below then comes
    # when its model is done, not all of them at the end.
    jobs.sort(key=lambda job: -(job[1] / job[2] / "extension" / f"{job[0]}.kernels.h").stat().st_size)
    at_once = min(len(jobs), os.cpu_count() or 1)
    if progress is not None:
        how = f"{len(jobs)} extensions, {at_once} at a time, each" if len(jobs) > 1 else "1 extension,"
        progress(f"building {how} skipped when up to date (gcc -O3; {ext_build.estimate(len(jobs), at_once)})")
    start = time.perf_counter()

    def compiled(job):
        model, cwd, tree, lib, package = job
        module = ext_build.module_file(cwd / lib, model)
        before = module.stat().st_mtime_ns if module.is_file() else None
        # A process and a build folder per model: their shared sources' objects would otherwise be
        # written by two compilers at once. -P: a models folder's own numpy/ (the generated
        # modules) must not shadow NumPy.
        done = subprocess.run([sys.executable, "-P", "-m", "quadgen.ext_build", tree, lib, model], cwd=cwd, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        if done.returncode == 0 and package is not None:
            ext_build.install(cwd / lib, package, model)
        fresh = done.returncode == 0 and module.stat().st_mtime_ns != before
        return model, done.returncode, done.stdout, fresh

    failed = []
    with ThreadPoolExecutor(at_once) as pool:
        for finished in as_completed([pool.submit(compiled, job) for job in jobs]):
            model, code, output, fresh = finished.result()
            if code != 0:
                failed.append((model, output))
            elif progress is not None:
                progress(f"  {model:<20} {'compiled' if fresh else 'up to date':<12} {time.perf_counter() - start:6.2f} s")
    return failed


def refused(error: Exception) -> PipelineError:
    """A tree that cannot be read or written as asked: one line naming the path, exit status 2."""
    if isinstance(error, OSError):
        return PipelineError(f"{error.filename}: {error.strerror}; check the permissions of {error.filename}")
    return PipelineError(str(error))


def _silent(line: str) -> None:
    pass
