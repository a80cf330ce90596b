"""Running a study: its chunks flown in this process (the extension's threads) or on a Dask
cluster (one extension thread per worker), each chunk kept as it finishes (in DIR/chunks/, or in
memory without a folder), then the summary from the chunks read back in flight order.

The results do not depend on how the flights were split: each flight's draws come from its own
seed, and the extension computes each vehicle the same whatever the batch it is in.
"""

from __future__ import annotations

import dataclasses
import itertools
import sys
import uuid
from pathlib import Path

import numpy as np

from quadgen import ctrl_c
from quadgen.study import chunks, flights, folder, memory
from quadgen.study.rows import Rows
from quadgen.study.spec import Study, StudyError
from quadgen.study.spec import load as load_study
from quadgen.userfiles import printable

# Tasks in flight per worker thread on Dask: enough that a worker never waits for its next chunk.
WINDOW = 2


@dataclasses.dataclass(frozen=True)
class Results:
    """A study's flights: `rows` its chunks in flight order (read from DIR/chunks/ one at a time, or
    held in memory without a folder), each a row per flight ("flight", each varied quantity, each
    metric, "stopped", "success"); `summary` (a `quadgen.study.summary.Summary`); `paths` of the
    first save_paths flights, or None."""

    study: Study
    rows: Rows
    summary: object
    paths: dict[str, np.ndarray] | None

    @property
    def columns(self) -> dict[str, np.ndarray]:
        """Every flight's row in memory, one array per column: for a study that fits (flights.parquet
        holds those of one that does not)."""
        return self.rows.columns()


def run(study: Study | str | Path, client=None, out: str | Path | None = None, resume: bool = False,
        progress: bool = False, backend: str = "extension") -> Results:
    """Fly `study` (a Study, or a study file's path). client: a dask.distributed Client to fly the
    chunks on, else this process. out: a folder to keep each chunk in as it finishes (and where
    `resume` finds the whole ones of an earlier run), held for the run (`quadgen.study.folder`);
    with it, memory holds a chunk at a time, without it every flight's row. progress: a progress
    bar on stderr, and a line for each chunk not whole that is flown again."""
    study = load_study(study) if isinstance(study, (str, Path)) else study
    memory.check(study, streamed=out is not None)
    if out is None:
        return _run(study, client, None, resume, progress, backend)
    with folder.claimed(Path(out), _said(progress)):
        return _run(study, client, Path(out), resume, progress, backend)


def _said(progress: bool):
    """Where run says what it does beside its progress bar: stderr, when the bar is shown."""
    return (lambda line: print(f"quadgen: {line}", file=sys.stderr)) if progress else (lambda line: None)


def _run(study: Study, client, out: Path | None, resume: bool, progress: bool, backend: str) -> Results:
    from quadgen.study.summary import summarize

    plan = flights.plan(study, backend)
    fingerprint = chunks.fingerprint(plan, backend)
    kept: dict[tuple[int, int], Path | dict] = {}
    if out is not None:
        existing = chunks.finished(out, study, fingerprint, _said(progress))
        if existing and not resume:
            raise StudyError(f"{printable(out)}: holds {len(existing)} finished chunks of this study; add --resume to "
                             "fly the rest, or choose another --out")
        kept = dict(existing)
    pending = (bounds for bounds in chunks.grid(study) if bounds not in kept)
    bar = _bar(study, sum(stop - first for first, stop in kept), progress)
    flown = _on_cluster(client, plan, pending, backend) if client is not None else _here(plan, pending, backend)
    try:
        for (first, stop), columns in flown:
            if out is not None:
                chunks.write(out, fingerprint, first, stop, columns)
                kept[(first, stop)] = chunks.path_of(out, first, stop)  # on disk: memory holds no rows
            else:
                kept[(first, stop)] = columns
            bar.update(stop - first)
    finally:
        flown.close()  # now, while the client is open: its futures are cancelled
        bar.close()
    rows = Rows([kept[bounds] for bounds in chunks.grid(study)])
    summary = summarize(rows, study.varied, settle_band=study.settle_band, success=study.success.describe(study.settle_band))
    return Results(study, rows, summary, rows.paths())


def _here(plan, pending, backend):
    for first, stop in pending:
        yield (first, stop), flights.fly(plan, first, stop, backend=backend)


def _on_cluster(client, plan, pending, backend):
    """Each chunk a task of one extension thread; as they finish, in any order. At most WINDOW tasks
    per worker thread are submitted at a time, and each finished one is released once its rows are
    taken, so that neither the scheduler nor the workers hold more as the study grows. A worker lost
    mid-chunk is the scheduler's to retry: its chunk is kept once, here, when it is done. The plan
    (kilobytes) travels in each task rather than scattered once, so that a lost worker loses no
    data that other tasks need. A Ctrl-C is taken while the loop waits for a chunk, but held back
    through each call that runs on Dask's event loop (a result fetched, the tasks left cancelled):
    one landing inside such a call leaves Dask's own half-made state (distributed.utils.sync)
    behind a traceback."""
    from dask.distributed import as_completed

    run_id = uuid.uuid4().hex[:8]
    pending = iter(pending)
    futures = {}

    def submit(count: int) -> list:
        submitted = []
        for first, stop in itertools.islice(pending, count):
            future = client.submit(flights.fly, plan, first, stop, 1, backend, key=f"quadgen-study-{run_id}-{first}")
            futures[future] = (first, stop)
            submitted.append(future)
        return submitted

    window = WINDOW * max(1, sum(client.nthreads().values()))
    running = as_completed(submit(window))
    try:
        for future in running:
            bounds = futures.pop(future)
            with ctrl_c.held() as pressed:
                columns = future.result()
                future.release()
                for following in submit(1):
                    running.add(following)
            yield bounds, columns  # kept, then stopped
            if pressed:
                raise KeyboardInterrupt
    finally:
        with ctrl_c.held() as pressed:
            client.cancel(list(futures))
        if pressed:
            raise KeyboardInterrupt


class _Silent:
    def update(self, count): pass

    def close(self): pass


def _bar(study: Study, finished: int, progress: bool):
    """tqdm's bar of flights (flights per second and time left), when asked for and installed."""
    if not progress:
        return _Silent()
    try:
        from tqdm import tqdm
    except ModuleNotFoundError:
        print(f"flying {study.flights:,} flights (pip install tqdm for a progress bar)", file=sys.stderr)
        return _Silent()
    return tqdm(total=study.flights, initial=finished, unit="flight", unit_scale=True, file=sys.stderr,
                desc=printable(study.name), dynamic_ncols=True)
