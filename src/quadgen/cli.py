"""The `quadgen` command: derive, check and generate the model's code, build the extension, and
use the model: print a parameter set, fly a scenario, serve the dynamics explorer.

`generate`, `check` and `build` need the `generate` extra (and `build` a C compiler): in a
checkout they work on its generated/, anywhere on the user's models folder (`--airframe`, see
quadgen.user_models); `params`, `simulate` and `explore` need only the installed model. The model and the reference are
parameters ("module:function" and a module with `claims(model)` and `errata()`, and optionally
`latex_pieces()` to parse ahead), so another vehicle's derivation goes through the same
toolchain. Each step prints one line with its time. Nothing is written unless derivation and
check succeed, and a write, stopped anywhere, leaves the old tree or the new one (see
`quadgen.files`). The work is `quadgen.pipeline`'s and the runtime's: this module parses the
arguments and prints.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
from pathlib import Path

from quadgen import ctrl_c, pipeline
from quadgen.codegen import TABLE
from quadgen.errors import ParamsError

TARGETS = tuple(target.name for target in TABLE)


class CommandError(Exception):
    """A problem with the command line the user can fix: printed as one line, `quadgen: …`, with
    exit status `code`."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


def _say(line: str) -> None:
    print(line, flush=True)


def cmd_check(args: argparse.Namespace) -> int:
    """Derive, compare with the notes, and check that `--out` holds what the derivation generates,
    reading it under the lock that `generate` writes under. Models generated from an airframe file
    are checked with --airframe FILE; without it they are named as not checked."""
    pipeline.require_generate_extra("quadgen check")
    out, beside = _tree(args)
    notes = pipeline.read_notes(args.notes)
    checked = pipeline.check(pipeline.derive(args.model, args.airframe, _say), notes, args.identities, _say)
    print("every derived result equals the notes'")
    expected = pipeline.files(checked, TARGETS, pipeline.tree_models(out) | set(beside), _say)
    problems, others = pipeline.stale(expected, out, checked.names, _say)
    for problem in problems:
        print(f"quadgen: {problem}", file=sys.stderr)
    if not problems:
        print(f"{Path(out)}/ is what the derivation generates, file for file" + (
            f" (models {', '.join(sorted(checked.names))}; not checked here: {', '.join(sorted(others))}, "
            "made from airframe files: check each with --airframe FILE)" if others else ""))
    return 1 if problems else 0


def cmd_generate(args: argparse.Namespace) -> int:
    targets = tuple(t for t in args.targets.split(",") if t)
    unknown = set(targets) - set(TARGETS)
    if unknown:
        raise CommandError(f"unknown targets {sorted(unknown)}; known: {', '.join(TARGETS)}")
    pipeline.require_generate_extra("quadgen generate")
    out, beside = _tree(args)
    run = pipeline.generate_checked(out, targets, args.model, args.notes, args.identities, args.airframe,
                                    fresh=args.fresh, progress=_say, beside=beside)
    print(f"{out}/: {len(run.changed)} of {run.count} files changed" + "".join(f"\n  {p}" for p in run.changed))
    print(f"models: {', '.join(run.names)}")
    if beside:
        from quadgen.user_models import ENVIRONMENT

        chosen = f" --models {args.models}" if args.models else ""
        print(f"next: `quadgen build{chosen}` compiles the extension, then quadgen.load(airframe={run.names[0]!r})"
              + (f" with {ENVIRONMENT}={args.models} set" if args.models else "") + f"; `quadgen explore{chosen}` shows it")
    return 0


def _tree(args: argparse.Namespace) -> tuple[str, tuple[str, ...]]:
    """The tree `generate` or `check` works on, and the models its explorer page lists beside its
    own: the built-in models go to --out (generated/), a user's airframes to their models folder
    (quadgen.user_models), never into a checkout's tracked tree, which a wheel would ship."""
    from quadgen import user_models
    from quadgen.airframe import names as airframe_names

    if not args.airframe:
        return args.out or "generated", ()
    if args.out:
        raise CommandError("--airframe: a user's model goes to the models folder (--models DIR or "
                           f"{user_models.ENVIRONMENT}), not --out; drop --out")
    return str(user_models.folder(args.models)), airframe_names()


def cmd_params(args: argparse.Namespace) -> int:
    """Read a preset or a parameter file, validate it, and print it."""
    from quadgen.params import layout
    from quadgen.userfiles import printable

    params = _vehicle_params(args.source)
    title = printable(params.name)  # the file's text, escaped for the terminal
    print(f"{title}: {printable(params.source)}" if params.source else title)
    if params.airframe:
        print(f"  airframe {printable(params.airframe)}")
    rules, _ = layout(params.airframe)  # the parameters of its airframe's model
    for name, unit, _ in rules:
        print(f"  {name:<4} = {getattr(params, name)!r:<14} {unit}")
    print(f"  rotor speed in [{params.sigma_min!r}, {params.sigma_max!r}] rad/s")
    return 0


def _vehicle_params(source: str):
    from quadgen.params import Params

    return Params.from_toml(source) if source.endswith(".toml") or os.sep in source else Params.preset(source)


def _assignments(pairs: list[str] | None, option: str, known: tuple[str, ...], problem) -> dict[str, float]:
    """NAME=VALUE pairs of an option as numbers, each NAME one of `known` and its value one that
    problem(name, value) finds nothing wrong with."""
    values = {}
    for pair in pairs or []:
        name, _, text = pair.partition("=")
        if name not in known or not text:
            raise CommandError(f"{option}: expected NAME=VALUE with NAME one of {', '.join(known)}, got {pair!r}")
        try:
            values[name] = float(text)
        except ValueError:
            raise CommandError(f"{option}: {name} must be a number, got {text!r}") from None
        if wrong := problem(name, values[name]):
            raise CommandError(f"{option}: {wrong}")
    return values


def cmd_export_controller(args: argparse.Namespace) -> int:
    """Design the LQR of a vehicle at its control period and write the firmware files with its
    gains baked in, or, with --format crazyflie-app, the Crazyflie firmware app that flies it."""
    import dataclasses

    import numpy as np

    from quadgen import control, runtime
    from quadgen.control import crazyflie
    from quadgen.control.export import (DEFAULT_PERIOD, ExportError, firmware_texts, period_problem, setpoint_problem,
                                        structural_zeros, write_export)
    from quadgen.control.weights import tolerance_problem
    from quadgen.userfiles import printable

    params = _vehicle_params(args.vehicle)
    model = runtime.load("numpy", airframe=params.airframe or runtime.backends.DEFAULT_MODEL)
    app = args.format == "crazyflie-app"
    dt = DEFAULT_PERIOD if args.dt is None else args.dt
    if app and isinstance(constants := crazyflie.firmware_constants(model, params), str):
        raise CommandError(f"{printable(args.vehicle)}: {constants}")
    fields = tuple(field.name for field in dataclasses.fields(control.Tolerances))
    tolerances = control.Tolerances(**_assignments(args.tolerance, "--tolerance", fields, tolerance_problem))
    setpoint = _assignments(args.setpoint, "--setpoint", model.metadata.SETPOINT,
                            lambda name, value: setpoint_problem(name, model.metadata.KINDS.get(name, "yaw"), value))
    if wrong := period_problem(dt) or (app and crazyflie.rate_problem(dt)):
        raise CommandError(f"--dt: {wrong}")
    try:
        x_ref = model.hover_state([setpoint.get(name, 0.0) for name in model.metadata.SETPOINT], params)
        Q, R = control.bryson(model, params, tolerances)
        design = structural_zeros(model, params, control.lqr(model, params, Q, R, dt, x_ref))
    except (ValueError, ArithmeticError, ModuleNotFoundError) as error:  # a design lqr cannot make, in its words
        raise CommandError(str(error)) from None
    command = f"quadgen export-controller {args.vehicle}" + "".join(
        f" --{option} {pair}" for option in ("tolerance", "setpoint") for pair in getattr(args, option) or [])
    command = printable(command + f" --dt {dt}" + (f" --format {args.format}" if app else ""))
    try:
        texts = (crazyflie.app_texts(model, design, params, command) if app
                 else firmware_texts(model.model_name, design, params, command))
        written = write_export(Path(args.out), texts)
    except (ExportError, ValueError) as error:  # ValueError: a gain beyond a float (c_float), before any write
        raise CommandError(str(error)) from None
    except OSError as error:
        raise pipeline.refused(error) from None
    zeros = int((design.K == 0).sum())
    print(f"LQR (dt = {dt} s, {zeros} of K's {design.K.size} gains structurally zero) for {printable(params.name)} "
          f"on the {model.model_name} airframe" + (", as a Crazyflie firmware app:" if app else ":"))
    for path in written:
        print(f"  wrote {printable(path)}")
    return 0


def cmd_build(args: argparse.Namespace) -> int:
    """Compile the extensions: quadgen._ext_<model> in place from generated/ in a checkout, as `pip
    install` would into a wheel, and the user's models' in their folder; only those whose sources
    changed."""
    from quadgen import user_models

    failed = pipeline.build(models=user_models.folder(args.models), progress=_say)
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
    """Fly a study file's flights (in chunks, here or on Dask) and write its results under --out.
    Whatever stops it (a bad file or argument, a full disk, Ctrl-C at any moment) is one line."""
    read: list = []
    try:
        with ctrl_c.delivered():
            code = _reported(args, Path(args.out), read)
    except KeyboardInterrupt:
        print(f"quadgen: interrupted; {_kept(read, Path(args.out))}", file=sys.stderr)
        code = 130
    ctrl_c.ending()
    return code


def _reported(args: argparse.Namespace, out: Path, read: list) -> int:
    """`_study`, what stops it (Ctrl-C aside) said in one line; its exit status."""
    from quadgen.study.spec import StudyError
    from quadgen.userfiles import printable

    try:
        _study(args, out, read)
        return 0
    except (StudyError, ModuleNotFoundError) as error:
        print(f"quadgen: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a full disk, a folder made read-only mid-study
        print(f"quadgen: {printable(error.filename or out)}: {error.strerror or error}; {_kept(read, out)}",
              file=sys.stderr)
        return 2


def _study(args: argparse.Namespace, out: Path, read: list) -> None:
    """`quadgen study`'s work; the study, once its file is read, appended to `read`. The folder is
    held (`quadgen.study.folder`) from before the cluster starts until the results are written."""
    from quadgen.study import folder, memory, output
    from quadgen.study.cluster import close, cluster_client, reach
    from quadgen.study.run import run
    from quadgen.study.spec import load as load_study
    from quadgen.study.summary import table
    from quadgen.userfiles import printable

    output.require()
    study = load_study(args.study)
    read.append(study)
    print(f"{printable(study.name)}: {study.flights:,} flights of {study.steps:,} steps (dt = {study.dt} s) in chunks of "
          f"{study.chunk:,}, {len(study.varied)} quantities varied", flush=True)
    memory.check(study, streamed=True)  # before the folder is made, as is a wrong address: nothing left behind
    if args.scheduler is not None:
        reach(args.scheduler)
    with folder.claimed(out, lambda line: print(f"quadgen: {line}", file=sys.stderr)):
        client = cluster = None
        try:
            if args.workers is not None or args.scheduler is not None:
                client, cluster = cluster_client(args.workers, args.scheduler)
                print(f"  on Dask: {client.scheduler.address}, {len(client.scheduler_info()['workers'])} workers",
                      flush=True)
            results = run(study, client, out, resume=args.resume, progress=True)
        finally:
            close(client, cluster)
        written = output.write(out, results)
    print(table(results.summary, printable(study.name)))
    for path in written:
        print(f"  wrote {printable(path)}", flush=True)


def _kept(read: list, out: Path) -> str:
    """What a stopped study leaves: the chunks on disk, or nothing flown before its file was read."""
    from quadgen.study import chunks
    from quadgen.userfiles import printable

    if not read:
        return "nothing was flown"
    study = read[0]
    return (f"{chunks.on_disk(out, study)} of {len(chunks.grid(study))} chunks are kept in {printable(out)}: run again "
            "with --resume to fly the rest and write the results")


def cmd_explore(args: argparse.Namespace) -> int:
    """Serve the explorer page on 127.0.0.1 and open it in the browser, until interrupted."""
    from quadgen import explorer_server

    try:
        explorer_server.serve(args.dir, args.port, not args.no_browser, models=args.models)
    except explorer_server.ServeError as error:
        raise CommandError(str(error)) from None
    return 0


def parser() -> argparse.ArgumentParser:
    from quadgen.airframe import names as airframe_names
    from quadgen.presets import names as preset_names
    from quadgen.user_models import DEFAULT as MODELS_DEFAULT, ENVIRONMENT as MODELS_ENVIRONMENT

    top = argparse.ArgumentParser(prog="quadgen", description=__doc__.split("\n\n")[0].replace("\n", " "))
    commands = top.add_subparsers(dest="command", required=True)

    def with_sources(sub: argparse.ArgumentParser) -> argparse.ArgumentParser:
        sub.add_argument("--model", default=pipeline.DEFAULT_MODEL, help="module:function that returns a quadgen.Model "
                                                                "(given an airframe, where it takes one)")
        sub.add_argument("--airframe", action="append", metavar="FILE",
                         help="an airframe file (TOML) to derive the model of, instead of the built-in airframes "
                              f"({', '.join(airframe_names())}); repeatable. Its model goes to the models folder (--models), "
                              "beside the others there")
        sub.add_argument("--notes", default=pipeline.DEFAULT_NOTES, help="module with claims(model) and errata()")
        sub.add_argument("--identities", default=pipeline.DEFAULT_IDENTITIES,
                         help="module with claims(model): what the model exports, against its own results")
        return with_models(sub)

    def with_models(sub: argparse.ArgumentParser) -> argparse.ArgumentParser:
        sub.add_argument("--models", metavar="DIR", help="your models folder, where --airframe's models go "
                                                         f"(default: ${MODELS_ENVIRONMENT}, else {MODELS_DEFAULT})")
        return sub

    check = with_sources(commands.add_parser("check", help="derive, compare with the notes, verify generated/"))
    check.add_argument("--out", help="generated folder to verify (default: generated; with --airframe, the models folder)")
    check.set_defaults(run=cmd_check)
    generate = with_sources(commands.add_parser("generate", help="derive, check, and write generated/"))
    generate.add_argument("--out", help="output folder of the built-in models (default: generated)")
    generate.add_argument("--fresh", action="store_true", help="derive again even where a run with the same inputs "
                                                               "was derived and checked before (build/generate-cache)")
    generate.add_argument("--targets", default=",".join(TARGETS), help="comma-separated, of: " + "; ".join(
        f"{target.name} ({target.about})" for target in TABLE))
    generate.set_defaults(run=cmd_generate)
    with_models(commands.add_parser("build", help="compile the extensions (one per model): in place from generated/ in a "
                                                  "checkout, and your models' in their folder")).set_defaults(run=cmd_build)
    params = commands.add_parser("params", help="validate and print a preset or a parameter file (TOML)")
    params.add_argument("source", help=f"a preset name ({', '.join(preset_names())}) or a path to a .toml file")
    params.set_defaults(run=cmd_params)
    exported = commands.add_parser("export-controller", help="design an LQR about hover and write the firmware files "
                                                             "(single precision) with its gains baked into a header")
    exported.add_argument("vehicle", help=f"a preset ({', '.join(preset_names())}) or a parameter file (.toml): its "
                                          "airframe's model is the one exported")
    exported.add_argument("--out", required=True, help="folder for <airframe>.h, <airframe>.c, <airframe>_gains.h and the "
                                                       "example program (or the Crazyflie app's folder)")
    exported.add_argument("--dt", type=float, help="the control period (s) the discrete LQR is designed for (default: "
                                                   "quadgen.control.export.DEFAULT_PERIOD, 0.002 s, the Crazyflie's 500 Hz)")
    exported.add_argument("--format", choices=("firmware", "crazyflie-app"), default="firmware",
                          help="firmware: the float model, the gains and an example program (default); crazyflie-app: "
                               "an out-of-tree controller app of Bitcraze's Crazyflie firmware")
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
    explore.add_argument("--dir", help="the folder served (default: your models folder's page where you generated "
                                       "one, else the installed explorer, generated/explorer in a checkout)")
    with_models(explore)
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
    try:
        args = parser().parse_args(argv)
    except KeyboardInterrupt:  # while the parser imports what it lists
        print("quadgen: interrupted; nothing was done", file=sys.stderr)
        return 130
    try:
        return args.run(args)
    except (CommandError, pipeline.PipelineError, ParamsError) as error:
        print(f"quadgen: {error}", file=sys.stderr)
        return getattr(error, "code", 2)
    except Exception as error:
        if type(error).__name__ != "CheckFailed":  # quadgen.check needs SymPy: not imported here
            raise
        print(f"quadgen: the check against the notes failed; nothing was written.\n{error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
