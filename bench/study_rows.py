"""The study rows of `make bench`: closed-loop flights with their metrics reduced in C, per core;
a whole study in this process; the same study on local Dask clusters of one and two workers (one
extension thread each), and what a chunk costs the scheduler.

The vehicle, controller and draws are examples/hover_study.toml's, with more flights.
"""

from __future__ import annotations

import dataclasses
import importlib
import time
from pathlib import Path


import quadgen
from quadgen.study import flights
from quadgen.study.draws import draw, vehicles
from quadgen.study.run import run
from quadgen.study.spec import load

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "hover_study.toml"


def _best(call, repeats: int) -> float:
    """The shortest of `repeats` calls, in seconds."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return min(times)


def _sized(flight_count: int, steps: int, chunk: int):
    study = load(EXAMPLE)
    return dataclasses.replace(study, flights=flight_count, steps=steps, chunk=chunk, save_paths=0)


def kernel_rates(vehicle_count: int, steps: int, repeats: int) -> dict[str, float]:
    """Vehicle-steps per second of model.flight_metrics on one and on two threads, and of
    model.closed_loop (every path kept) on one."""
    study = _sized(vehicle_count, steps, vehicle_count)
    plan = flights.plan(study)
    p, x0, bias = vehicles(study, draw(study, 0, vehicle_count), vehicle_count)
    model = quadgen.load(airframe=study.airframe)
    extension = importlib.import_module(f"quadgen._ext_{study.airframe}")
    arguments = dict(bias=bias, rotor_limits=plan.rotor_limits, mixer_params=study.params)

    def metrics():
        model.flight_metrics(x0, plan.controller, study.dt, p, steps, study.settle_band, **arguments)

    def paths():
        model.closed_loop(x0, plan.controller, study.dt, p, steps, on_singular="stop", **arguments)

    rates = {}
    for threads in (1, 2):
        extension.threads(threads)
        rates[f"flight_metrics, {threads} thread{'s' if threads > 1 else ''}"] = vehicle_count * steps / _best(
            metrics, repeats)
    extension.threads(1)
    rates["closed_loop (paths kept), 1 thread"] = vehicle_count * steps / _best(paths, repeats)
    extension.threads(0)
    return rates


def study_rates(flight_count: int, steps: int, chunk: int, tiny: bool) -> tuple[dict[str, float], float]:
    """Vehicle-steps per second of a whole study (draws included) here on one thread and on
    LocalClusters of one and two workers; and the scheduler's cost per chunk (s)."""
    from dask.distributed import Client, LocalCluster

    study = _sized(flight_count, steps, chunk)
    total = flight_count * steps
    extension = importlib.import_module(f"quadgen._ext_{study.airframe}")
    extension.threads(1)
    rates = {"in this process, 1 thread": total / _best(lambda: run(study), 1)}
    extension.threads(0)
    overhead = float("nan")
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
                Client(cluster) as client:
            run(_sized(workers * 2, 2, 1), client)  # the workers import quadgen and the extension first
            rates[f"Dask, {workers} worker{'s' if workers > 1 else ''}"] = total / _best(lambda: run(study, client), 1)
            if workers == 2:
                empty = _sized(40 if tiny else 400, 1, 1)  # a chunk of one flight of one step: the scheduler alone
                overhead = _best(lambda: run(empty, client), 1) / empty.flights
    return rates, overhead


def section(tiny: bool) -> str:
    vehicle_count, steps = (16, 10) if tiny else (10_000, 1000)
    kernel = kernel_rates(vehicle_count, steps, 1 if tiny else 3)
    study_size = (64, 10, 16) if tiny else (100_000, 1000, 5000)
    whole, overhead = study_rates(*study_size, tiny)
    lines = ["| what | vehicle-steps per second |", "| --- | ---: |"]
    lines += [f"| {name} ({vehicle_count:,} vehicles × {steps:,} steps) | {rate:.3g} |" for name, rate in kernel.items()]
    lines += [f"| study, {name} ({study_size[0]:,} flights × {study_size[1]:,} steps, chunks of {study_size[2]:,}) "
              f"| {rate:.3g} |" for name, rate in whole.items()]
    two, one = whole["Dask, 2 workers"], whole["Dask, 1 worker"]
    lines.append("")
    lines.append(f"Two workers against one: {two / one:.2f}×. A chunk costs the scheduler {overhead * 1e3:.2f} ms "
                 f"(chunks of one flight of one step on two workers). A study's rate includes each flight's draws "
                 f"(its own SeedSequence and Generator) and, on Dask, sending the chunks' rows back.")
    return "\n".join(lines)


if __name__ == "__main__":
    import sys

    print(section("--tiny" in sys.argv))
