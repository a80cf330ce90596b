"""The `quadgen` command: derive, check and generate the model's code, build the extension, and
use the model: print a parameter set, fly a scenario, serve the dynamics explorer.

`generate`, `check` and `build` work in a checkout (they need the `generate` extra); `params`,
`simulate` and `explore` need only the installed model. The model and the reference are
parameters ("module:function" and a module with `claims(model)` and `errata()`, and optionally
`latex_pieces()` to parse ahead), so another vehicle's derivation goes through the same
toolchain. Each step prints one line with its time. Nothing is written unless derivation and
check succeed, and a write, stopped anywhere, leaves the old tree or the new one (see
`quadgen.files`).
"""

from __future__ import annotations

import argparse
import functools
import importlib
import importlib.util
import inspect
import os
import shutil
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from quadgen.codegen import TABLE
from quadgen.codegen import TARGETS as CODE_TARGETS
from quadgen.errors import ParamsError

DEFAULT_MODEL = "derivation.quadrotor:derive"
DEFAULT_NOTES = "derivation.notes"
DEFAULT_IDENTITIES = "derivation.identities"
TARGETS = tuple(target.name for target in TABLE)
# What `generate` and `check` import beyond the runtime: the `generate` extra.
GENERATE_EXTRA = ("sympy", "jinja2", "antlr4")


class CommandError(Exception):
    """A problem the user can fix: printed as one line, `quadgen: …`, with exit status `code`."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


def require_generate_extra(command: str) -> None:
    """Say in one line what to install when the generation tools are missing (a wheel install)."""
    for module in GENERATE_EXTRA:  # found, not imported: a run served from the cache needs no SymPy
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            raise CommandError(f"{command} needs the generate extra ({module} is missing): "
                               "pip install 'quadgen[generate]', in a quadgen checkout")


@contextmanager
def step(label: str) -> Iterator[None]:
    start = time.perf_counter()
    yield
    print(f"{label:<34} {time.perf_counter() - start:6.2f} s", flush=True)


def _import(module: str, option: str):
    # A derivation lives in the user's checkout, beside src/: import it from the working folder.
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as error:
        if error.name is None or not module.startswith(error.name):
            raise
        raise CommandError(f"no module {module!r} here ({option}): run quadgen from a quadgen checkout "
                           f"(the folder with derivation/), or pass {option} MODULE") from None


def model_builders(spec: str, airframe_files: list[str] | None = None) -> list:
    """(airframe, call) for each Model the `module:function` builds, each call made when its turn
    comes: one per airframe when it takes one (the built-in airframes, the notes' own first, or
    the airframe files given), else one, with no airframe."""
    from quadgen import airframe as airframes

    module, _, function = spec.partition(":")
    if not module or not function:
        raise CommandError(f"--model must be module:function, got {spec!r}")
    build = getattr(_import(module, "--model"), function, None)
    if build is None:
        raise CommandError(f"--model: {module} has no function {function!r}")
    if not inspect.signature(build).parameters:
        if airframe_files:
            raise CommandError(f"--airframe: {spec} takes no airframe (it builds one model)")
        return [(None, build)]
    try:
        chosen = [airframes.from_toml(path) for path in airframe_files] if airframe_files else [
            airframes.builtin(name) for name in sorted(airframes.names(), key=lambda n: (n != airframes.NOTES_LAYOUT, n))]
    except airframes.AirframeError as error:
        raise CommandError(str(error)) from None
    if airframe_files:
        taken = [a.name for a in chosen if a.name in airframes.names()]
        if taken:
            raise CommandError(f"--airframe: the name {taken[0]!r} is a built-in airframe's; give your airframe another name")
    names = [a.name for a in chosen]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise CommandError(f"--airframe: two airframes named {twice[0]!r}")
    return [(a, functools.partial(build, a)) for a in chosen]


def derive_and_check(model_spec: str, notes_spec: str, targets=(), identities_spec: str | None = DEFAULT_IDENTITIES,
                     airframe_files: list[str] | None = None, tree_models=()) -> tuple[dict[str, str], list[str]]:
    """Derive each model (one per airframe), generate the files of `targets` in memory, and
    compare each derivation with the notes (whose LaTeX a second process parses meanwhile) and
    with the model's own identities; the reports come last, as they show the verdicts. Returns
    the files and the models' names; nothing is written here. `tree_models`: the models already in
    the tree, which the write keeps where this run does not make them (the explorer's page lists
    them too).

    A derivation that stops at a step, or code generation that fails, is reported through the
    check: the first result that differs from the notes, else the step that failed and why."""
    from quadgen import explorer_tables
    from quadgen.check import require_partial
    from quadgen.codegen import explorer
    from quadgen.latex import read_ahead
    from quadgen.model import DerivationFailed, Model

    notes = _import(notes_spec, "--notes")
    identities = _import(identities_spec, "--identities") if identities_spec else None
    parsed = read_ahead(notes.latex_pieces() if hasattr(notes, "latex_pieces") else [])

    def notes_claims(model):
        with step(f"read the notes ({notes_spec})"):
            parsed()
            try:
                return notes.claims(model)
            except ValueError as error:  # LaTeX that does not parse, or a model the notes do not describe
                raise CommandError(f"cannot compare {model_spec} with {notes_spec}: {error}", 1) from None

    files: dict[str, str] = {}
    models = []
    for airframe, build in model_builders(model_spec, airframe_files):
        try:
            with step(f"{airframe.name}: derive" if airframe else f"derive ({model_spec})"):
                model = build()
        except DerivationFailed as failure:
            require_partial(failure, notes_claims(failure))
        if not isinstance(model, Model):
            raise CommandError(f"{model_spec} returned {type(model).__name__}, not a quadgen.Model")
        files.update(_model_files(model, targets, notes_claims, identities, notes))
        models.append(model)
    names = [model.name for model in models]
    if "explorer" in targets:
        files.update(explorer.shared_files(sorted({*names, *tree_models}), models[0].names("p"), models[0].source,
                                           explorer_tables.preset_table(models[0].names("p")), explorer_tables.bryson_table()))
    return files, names


def _model_files(model, targets, notes_claims, identities, notes) -> dict[str, str]:
    """One model's files, after its check (see derive_and_check)."""
    from quadgen import codegen
    from quadgen.check import require
    from quadgen.codegen import safe_names
    from quadgen.report import report

    try:
        safe_names.validate(model)
    except safe_names.InvalidModel as error:
        raise CommandError(str(error)) from None
    files: dict[str, str] = {}
    generation_failed = None
    try:
        if set(targets) & set(CODE_TARGETS):
            with step(f"{model.name}: common-subexpressions"):
                code = codegen.straight_lines(model)
        for target in CODE_TARGETS:
            if target in targets:
                with step(f"{model.name}: generate {target}"):
                    files.update(codegen.files(target, model, code))
    except Exception as error:  # a wrong model can break a printer: the check names what is wrong
        generation_failed = error
    claims = notes_claims(model) + (identities.claims(model) if identities else [])
    with step(f"{model.name}: check {len(claims)} claims"):
        verdicts = require(model, claims)
    if generation_failed is not None:
        raise generation_failed
    if "report" in targets:
        with step(f"{model.name}: render the report"):
            files[f"report/{model.name}.md"] = report(model, verdicts, notes.errata())
    return files


def cmd_check(args: argparse.Namespace) -> int:
    """Derive, compare with the notes, and check that `--out` holds what the derivation generates,
    reading it under the lock that `generate` writes under. Models generated from an airframe file
    are checked with --airframe FILE; without it they are named as not checked."""
    from quadgen.files import TreeError, folder, locked, model_of, models_in, read_tree, verify

    require_generate_extra("quadgen check")
    out = Path(args.out)
    tree_models = _tree_models(out)
    expected, names = derive_and_check(args.model, args.notes, TARGETS, args.identities, args.airframe, tree_models)
    print("every derived result equals the notes'")
    try:
        out = folder(out)
        with locked(out, exclusive=False, say=_say):
            problems = verify(out)
            present = read_tree(out)
    except (TreeError, OSError) as error:
        raise _refused(error) from None
    others = models_in(present) - set(names)
    edited = {problem.split(":")[0] for problem in problems}
    for path in sorted(set(expected) | set(present)):
        if path not in expected and model_of(path) in others:
            continue
        if expected.get(path, "").encode() != present.get(path) and str(out / path) not in edited:
            problems.append(f"{out / path}: stale, not what the derivation generates now (run `make generate`)")
    for problem in problems:
        print(f"quadgen: {problem}", file=sys.stderr)
    if not problems:
        print(f"{out}/ is what the derivation generates, file for file" + (
            f" (models {', '.join(sorted(names))}; not checked here: {', '.join(sorted(others))}, "
            "made from airframe files: check each with --airframe FILE)" if others else ""))
    return 1 if problems else 0


def _tree_models(out: Path) -> set[str]:
    """The models the tree at `out` holds already (none where it holds no manifest yet)."""
    from quadgen.files import TreeError, recorded_models

    try:
        return recorded_models(out)
    except (TreeError, OSError):
        return set()  # the write or the check names the problem with the tree


def cmd_generate(args: argparse.Namespace) -> int:
    from quadgen import derived_cache
    from quadgen.files import TreeError, folder, write_tree

    targets = tuple(t for t in args.targets.split(",") if t)
    unknown = set(targets) - set(TARGETS)
    if unknown:
        raise CommandError(f"unknown targets {sorted(unknown)}; known: {', '.join(TARGETS)}")
    require_generate_extra("quadgen generate")
    out = Path(args.out)
    try:
        folder(out)  # a file or a device at --out is refused before the derivation, untouched
    except TreeError as error:
        raise _refused(error) from None
    tree_models = _tree_models(out)
    key = None if args.fresh else derived_cache.run_key(args.model, args.notes, args.identities, targets, args.airframe,
                                                         tree_models)
    cached = derived_cache.load(key) if key else None
    if cached:
        files, names = cached
        print(f"derived, checked and generated before from the same inputs ({derived_cache.FOLDER}/; --fresh derives again)")
    else:
        files, names = derive_and_check(args.model, args.notes, targets, args.identities, args.airframe, tree_models)
        if key:
            derived_cache.store(key, files, names)
    try:
        with step(f"write {len(files)} files to {args.out}"):
            changed = write_tree(out, files, replaced=targets, say=_say, models=names)
    except TreeError as error:
        raise _refused(error) from None
    print(f"{args.out}/: {len(changed)} of {len(files)} files changed" + "".join(f"\n  {p}" for p in changed))
    print(f"models: {', '.join(names)}")
    return 0


def _say(line: str) -> None:
    print(line, flush=True)


def _refused(error: Exception) -> CommandError:
    """A tree that cannot be read or written as asked: one line naming the path, exit status 2."""
    if isinstance(error, OSError):
        return CommandError(f"{error.filename}: {error.strerror}; check the permissions of {error.filename}")
    return CommandError(str(error))


def cmd_params(args: argparse.Namespace) -> int:
    """Read a preset or a parameter file, validate it, and print it."""
    from quadgen.params import NAMES, UNITS, Params
    from quadgen.userfiles import printable

    params = _vehicle_params(args.source)
    title = printable(params.name)  # the file's text, escaped for the terminal
    print(f"{title}: {printable(params.source)}" if params.source else title)
    if params.airframe:
        print(f"  airframe {printable(params.airframe)}")
    for name in NAMES:
        print(f"  {name:<4} = {getattr(params, name)!r:<14} {UNITS[name]}")
    print(f"  rotor speed in [{params.sigma_min!r}, {params.sigma_max!r}] rad/s")
    return 0


def _vehicle_params(source: str):
    from quadgen.params import Params

    return Params.from_toml(source) if source.endswith(".toml") or os.sep in source else Params.preset(source)


def _assignments(pairs: list[str] | None, option: str, known: tuple[str, ...]) -> dict[str, float]:
    """NAME=VALUE pairs of an option as numbers, each NAME one of `known`."""
    values = {}
    for pair in pairs or []:
        name, _, text = pair.partition("=")
        if name not in known or not text:
            raise CommandError(f"{option}: expected NAME=VALUE with NAME one of {', '.join(known)}, got {pair!r}")
        try:
            values[name] = float(text)
        except ValueError:
            raise CommandError(f"{option}: {name} must be a number, got {text!r}") from None
    return values


def cmd_export_controller(args: argparse.Namespace) -> int:
    """Design the LQR of a vehicle and write the firmware files with its gains baked in."""
    import dataclasses

    import numpy as np

    from quadgen import control, runtime
    from quadgen.control.export import export
    from quadgen.control.lqr import HOVER_FREE
    from quadgen.userfiles import printable

    params = _vehicle_params(args.vehicle)
    model = runtime.load("numpy", airframe=params.airframe or runtime.backends.DEFAULT_MODEL)
    fields = tuple(field.name for field in dataclasses.fields(control.Tolerances))
    try:
        tolerances = control.Tolerances(**_assignments(args.tolerance, "--tolerance", fields))
        setpoint = _assignments(args.setpoint, "--setpoint", HOVER_FREE)
        x_ref = np.array([setpoint.get(name, 0.0) for name in model.state_names])
        Q, R = control.bryson(model, params, tolerances)
        design = control.lqr(model, params, Q, R, args.dt, x_ref)
    except (ValueError, ModuleNotFoundError) as error:
        raise CommandError(str(error)) from None
    kind = "continuous" if args.dt is None else f"dt = {args.dt} s"
    command = f"quadgen export-controller {args.vehicle}" + "".join(
        f" --{option} {pair}" for option in ("tolerance", "setpoint") for pair in getattr(args, option) or [])
    command += f" --dt {args.dt}" if args.dt is not None else ""
    try:
        written = export(Path(args.out), model.model_name, design, params, printable(command))
    except OSError as error:
        raise _refused(error) from None
    print(f"LQR ({kind}) for {printable(params.name)} on the {model.model_name} airframe:")
    for path in written:
        print(f"  wrote {printable(path)}")
    return 0


def cmd_build(args: argparse.Namespace) -> int:
    """Compile the extensions quadgen._ext_<model> in place from generated/, as `pip install`
    would into a wheel; only those whose sources changed."""
    root = Path(__file__).resolve().parents[2]
    if not (root / "setup.py").is_file():
        raise CommandError("build compiles the extension in a quadgen checkout; an installed quadgen has it built")
    print("building the extensions from generated/ (gcc -O3; a minute when the C changed)", flush=True)
    models = sorted(path.stem for path in (root / "generated/extension").glob("*.c"))
    with step("build the extensions (in place)"):
        # One process per model, side by side, each in a build folder of its own (their shared
        # sources' objects would otherwise be written by two compilers at once).
        builds = [subprocess.Popen([sys.executable, "setup.py", "--quiet", "build_ext", "--inplace",
                                    f"--build-temp=build/temp-{model}"], cwd=root, text=True,
                                   env={**os.environ, "QUADGEN_BUILD_MODEL": model},
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT) for model in models]
        outputs = [build.communicate()[0] for build in builds]
    failed = [(model, output) for model, build, output in zip(models, builds, outputs) if build.returncode != 0]
    for model, output in failed:
        print(f"quadgen: building the {model} extension failed:\n{output}", file=sys.stderr)
    return 1 if failed else 0


def cmd_simulate(args: argparse.Namespace) -> int:
    """Fly a scenario file; write its trajectory (CSV), a figure (PNG) and, with --animate, a GIF."""
    from quadgen import simulate
    from quadgen.userfiles import printable

    try:
        scenario = simulate.load(args.scenario)
        print(simulate.describe(scenario))
        if args.animate and not shutil.which("ffmpeg"):
            print("  no ffmpeg on PATH: writing the GIF only (install ffmpeg for an MP4 too)")
        written, stopped = simulate.run(args.scenario, args.out, args.animate, args.backend)
    except simulate.ScenarioError as error:
        print(f"quadgen: {error}", file=sys.stderr)
        return 2
    for path in written:
        print(f"  wrote {printable(path)}")
    if stopped:
        print(f"quadgen: {printable(args.scenario)}: the rollout stopped: {stopped}", file=sys.stderr)
        return 1
    return 0


def cmd_study(args: argparse.Namespace) -> int:
    """Fly a study file's flights (in chunks, here or on Dask) and write its results under --out."""
    from quadgen.study import output
    from quadgen.study.run import cluster_client, run
    from quadgen.study.spec import StudyError
    from quadgen.study.spec import load as load_study
    from quadgen.study.summary import table
    from quadgen.userfiles import printable

    client = cluster = None
    out = Path(args.out)
    try:
        output.require()
        study = load_study(args.study)
        print(f"{study.name}: {study.flights:,} flights of {study.steps:,} steps (dt = {study.dt} s) in chunks of "
              f"{study.chunk:,}, {len(study.varied)} quantities varied")
        if args.workers is not None or args.scheduler is not None:
            client, cluster = cluster_client(args.workers, args.scheduler)
            print(f"  on Dask: {client.scheduler.address}, {len(client.scheduler_info()['workers'])} workers")
        results = run(study, client, out, resume=args.resume, progress=True)
        written = output.write(out, results)
    except StudyError as error:
        print(f"quadgen: {error}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as error:
        print(f"quadgen: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        from quadgen.study import chunks

        kept = len(chunks.finished(out, study)) if (out / chunks.FOLDER).is_dir() else 0
        print(f"quadgen: interrupted; {kept} of {len(chunks.grid(study))} chunks are kept in {printable(out)}: "
              f"run again with --resume to fly the rest", file=sys.stderr)
        return 130
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    print(table(results.summary, study.name))
    for path in written:
        print(f"  wrote {printable(path)}")
    return 0


def cmd_explore(args: argparse.Namespace) -> int:
    """Serve the explorer page on 127.0.0.1 and open it in the browser, until interrupted."""
    from quadgen import explorer_server

    try:
        explorer_server.serve(args.dir, args.port, not args.no_browser)
    except explorer_server.ServeError as error:
        raise CommandError(str(error)) from None
    return 0


def parser() -> argparse.ArgumentParser:
    from quadgen.airframe import names as airframe_names
    from quadgen.presets import names as preset_names

    top = argparse.ArgumentParser(prog="quadgen", description=__doc__.split("\n\n")[0].replace("\n", " "))
    commands = top.add_subparsers(dest="command", required=True)

    def with_sources(sub: argparse.ArgumentParser) -> argparse.ArgumentParser:
        sub.add_argument("--model", default=DEFAULT_MODEL, help="module:function that returns a quadgen.Model "
                                                                "(given an airframe, where it takes one)")
        sub.add_argument("--airframe", action="append", metavar="FILE",
                         help="an airframe file (TOML) to derive the model of, instead of the built-in airframes "
                              f"({', '.join(airframe_names())}); repeatable. The other models in --out are kept")
        sub.add_argument("--notes", default=DEFAULT_NOTES, help="module with claims(model) and errata()")
        sub.add_argument("--identities", default=DEFAULT_IDENTITIES,
                         help="module with claims(model): what the model exports, against its own results")
        return sub

    check = with_sources(commands.add_parser("check", help="derive, compare with the notes, verify generated/"))
    check.add_argument("--out", default="generated", help="generated folder to verify (default: generated)")
    check.set_defaults(run=cmd_check)
    generate = with_sources(commands.add_parser("generate", help="derive, check, and write generated/"))
    generate.add_argument("--out", default="generated", help="output folder (default: generated)")
    generate.add_argument("--fresh", action="store_true", help="derive again even where a run with the same inputs "
                                                               "was derived and checked before (build/generate-cache)")
    generate.add_argument("--targets", default=",".join(TARGETS), help="comma-separated, of: " + "; ".join(
        f"{target.name} ({target.about})" for target in TABLE))
    generate.set_defaults(run=cmd_generate)
    commands.add_parser("build", help="compile the extensions (one per model) in place from generated/").set_defaults(run=cmd_build)
    params = commands.add_parser("params", help="validate and print a preset or a parameter file (TOML)")
    params.add_argument("source", help=f"a preset name ({', '.join(preset_names())}) or a path to a .toml file")
    params.set_defaults(run=cmd_params)
    exported = commands.add_parser("export-controller", help="design an LQR about hover and write the firmware files "
                                                             "(single precision) with its gains baked into a header")
    exported.add_argument("vehicle", help=f"a preset ({', '.join(preset_names())}) or a parameter file (.toml): its "
                                          "airframe's model is the one exported")
    exported.add_argument("--out", required=True, help="folder for <airframe>.h, <airframe>.c and <airframe>_gains.h")
    exported.add_argument("--dt", type=float, help="the control period (s): a discrete LQR for it (default: continuous)")
    exported.add_argument("--tolerance", action="append", metavar="NAME=VALUE",
                          help="Bryson's rule: position, velocity, yaw, attitude, rate (SI units) or rotor_thrust "
                               "(a fraction of the hover thrust); repeatable")
    exported.add_argument("--setpoint", action="append", metavar="NAME=VALUE",
                          help="the hover state held: q1, q2, q3 (m), theta1 (rad); the rest 0; repeatable")
    exported.set_defaults(run=cmd_export_controller)
    simulate = commands.add_parser("simulate", help="fly a scenario file: trajectory (CSV), figure (PNG), --animate (GIF)")
    simulate.add_argument("scenario", help="a scenario file (TOML), e.g. examples/hover.toml")
    simulate.add_argument("--out", default=".", help="folder for the files written (default: the current one)")
    simulate.add_argument("--animate", action="store_true", help="also write a GIF of the vehicle (and an MP4 where ffmpeg exists)")
    simulate.add_argument("--backend", default="extension", choices=("extension", "numpy"), help="the model to fly (default: extension)")
    simulate.set_defaults(run=cmd_simulate)
    study = commands.add_parser("study", help="fly a Monte-Carlo study file: a row per flight (Parquet), a summary, "
                                              "figures, and the worst flights as scenarios")
    study.add_argument("study", help="a study file (TOML), e.g. examples/hover_study.toml")
    study.add_argument("--out", default="study", help="folder for the results (default: ./study)")
    where = study.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_positive_count, help="fly on a local Dask cluster of N worker processes")
    where.add_argument("--scheduler", help="fly on the Dask cluster of this scheduler (e.g. tcp://10.0.0.1:8786)")
    study.add_argument("--resume", action="store_true", help="keep the chunks already in --out and fly the rest")
    study.set_defaults(run=cmd_study)
    explore = commands.add_parser("explore", help="serve the dynamics explorer on 127.0.0.1 and open the browser")
    explore.add_argument("--port", type=int, default=8765, help="port on 127.0.0.1 (default 8765; 0 picks a free one)")
    explore.add_argument("--no-browser", action="store_true", help="only serve, do not open a browser")
    explore.add_argument("--dir", help="the folder served (default: the installed explorer, "
                                       "generated/explorer in a checkout)")
    explore.set_defaults(run=cmd_explore)
    return top


def _positive_count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except (CommandError, ParamsError) as error:
        print(f"quadgen: {error}", file=sys.stderr)
        return getattr(error, "code", 2)
    except Exception as error:
        if type(error).__name__ != "CheckFailed":  # quadgen.check needs SymPy: not imported here
            raise
        print(f"quadgen: the check against the notes failed; nothing was written.\n{error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
