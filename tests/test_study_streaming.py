"""A study streamed chunk by chunk: its summary is the exact one of every flight read back from
flights.parquet, its memory does not grow with its flights, a study that cannot fit is refused
before it flies; and its success means what the study file asks (settled, not overshot), checked
against the flights' saved paths."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import quadgen
from quadgen.control import ClosedLoop
from quadgen.control.metrics import NAMES, reduced
from quadgen.study import flights, output, quantiles, report
from quadgen.study.run import run
from quadgen.study.spec import StudyError, load
from quadgen.study.summary import PERCENTILES

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "hover_study.toml"
QUADGEN = [sys.executable, "-m", "quadgen.cli"]


def study_file(tmp_path: Path, replace: dict[str, str]) -> Path:
    body = EXAMPLE.read_text()
    for old, new in replace.items():
        assert old in body, old
        body = body.replace(old, new)
    path = tmp_path / "study.toml"
    path.write_text(body)
    return path


def order_statistics(values: np.ndarray) -> dict[str, float]:
    """p5 … p99 and the max, by sorting every value here (the summary's are found without that)."""
    ordered = np.sort(values)
    found = {key: float(ordered[max(math.ceil(len(ordered) * fraction) - 1, 0)])
             for key, fraction in PERCENTILES.items()}
    return {**found, "max": float(ordered[-1])}


def test_a_streamed_summary_is_the_exact_one_of_its_flights_read_back(tmp_path, monkeypatch):
    """Counts, percentiles (exact, though each chunk is read alone), the settled flights and the
    worst flights of a study of many chunks, against those of every row of flights.parquet at once.
    The selection's gathering is made small, so that it takes every path: histogram, ties, gathering."""
    pq = pytest.importorskip("pyarrow.parquet")
    monkeypatch.setattr(quantiles, "COLLECT", 64)
    monkeypatch.setattr(output, "ROW_GROUP", 100)
    path = study_file(tmp_path, {"flights = 2000": "flights = 700", "chunk = 500": "chunk = 37",
                                 "duration = 3.0": "duration = 2.0"})
    out = tmp_path / "out"
    results = run(load(path), out=out)
    output.write(out, results)
    table = pq.read_table(out / "flights.parquet")
    # chunks of 37 gathered to at least 100 rows: six groups of 111, then the last 34
    groups = pq.ParquetFile(out / "flights.parquet").metadata
    assert [groups.row_group(i).num_rows for i in range(groups.num_row_groups)] == [111] * 6 + [34]
    rows = {name: np.asarray(values) for name, values in table.to_pydict().items()}
    assert rows["flight"].tolist() == list(range(700))
    summary = results.summary
    assert (summary.flights, summary.successes) == (700, int(rows["success"].sum()))
    assert 0 < summary.successes < 700
    for name in NAMES:
        known = rows[name][~np.isnan(rows[name])]
        assert summary.percentiles[name] == order_statistics(known), name
        assert summary.nan[name] == 700 - known.size
    settling = rows["settling_time"]
    settled = settling[np.isfinite(settling)]
    assert summary.settled == settled.size and 0 < settled.size < 700
    assert summary.settling == order_statistics(settled)
    # the worst: failures first, each by its position error, largest first (no flight stopped here)
    failed = ~rows["success"]
    order = np.lexsort((rows["flight"], -rows["max_position_error"], ~failed))
    assert [flight["flight"] for flight in summary.worst] == rows["flight"][order[:5]].tolist()
    text = (out / "summary.md").read_text()
    assert "exact order statistics of every flight" in text


def _peak(study, out: Path) -> int:
    """tracemalloc's peak while `study` flies into `out` and its results are written."""
    tracemalloc.start()
    try:
        output.write(out, run(study, out=out))
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_streamed_study_holds_no_more_for_ten_times_the_flights(tmp_path, monkeypatch):
    """Flights of one step in chunks of 500: ten times the flights (100,000, whose rows alone are
    13 MB) may add the chunks' tracking, not their rows, nor anything else of one entry per flight. The fixed bounds (the selection's
    gathering, a Parquet row group, the failure scatter's points) are lowered, so that both sizes
    reach them."""
    monkeypatch.setattr(quantiles, "COLLECT", 1024)
    monkeypatch.setattr(output, "ROW_GROUP", 4096)
    monkeypatch.setattr(report, "POINTS", 500)
    path = study_file(tmp_path, {"duration = 3.0": "duration = 0.002", "chunk = 500": "chunk = 500",
                                 "save_paths = 4": "save_paths = 0"})
    base = load(path)
    small, large = (dataclasses.replace(base, flights=count) for count in (10_000, 100_000))
    _peak(small, tmp_path / "warm")  # matplotlib's and pyarrow's first use
    small_peak, large_peak = _peak(small, tmp_path / "small"), _peak(large, tmp_path / "large")
    rows = 100_000 * (8 * (2 + len(base.varied) + len(NAMES)) + 1)
    # measured: 0.65 MB more (the chunks' tracking, allocator slack); rows held would add 13 MB
    assert large_peak - small_peak < rows / 10, (small_peak, large_peak)


@pytest.mark.parametrize("replace, key", [
    ({"flights = 2000": "flights = 1000000000000000", "chunk = 500": "chunk = 1000000000000000"}, "chunk"),
    ({"flights = 2000": "flights = 10000000", "save_paths = 4": "save_paths = 10000000",
      "duration = 3.0": "duration = 30.0"}, "save_paths"),
    ({"flights = 2000": "flights = 9007199254740992", "chunk = 500": "chunk = 1000"}, "flights"),
    ({"flights = 2000": "flights = 1000000000000", "chunk = 500": "chunk = 1000"}, "flights"),  # 10⁹ chunks to track
])
def test_a_study_that_cannot_fit_in_memory_is_refused_before_it_flies(tmp_path, replace, key):
    path = study_file(tmp_path, replace)
    out = tmp_path / "out"
    done = subprocess.run([*QUADGEN, "study", str(path), "--out", str(out)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert f"key '{key}': needs about" in done.stderr and "more than this machine's" in done.stderr
    assert str(path) in done.stderr and "Traceback" not in done.stderr and not out.exists()


def test_without_a_folder_every_row_must_fit(tmp_path):
    """quadgen.study.run(file) holds every flight's row: a billion billion do not fit, and the
    message says how to stream them."""
    path = study_file(tmp_path, {"flights = 2000": "flights = 10000000000000", "chunk = 500": "chunk = 1000000"})
    with pytest.raises(StudyError, match=r"key 'flights': needs about .* give the study a folder"):
        run(load(path))


def test_success_means_settled_in_time_and_never_far_as_the_paths_show(tmp_path):
    """The example's success (settled into 5 cm within 3 s, never beyond 1.5× the start's distance,
    the attitude within 0.6 rad), decided here from each flight's saved path, against the study's."""
    path = study_file(tmp_path, {"flights = 2000": "flights = 48", "chunk = 500": "chunk = 20",
                                 "save_paths = 4": "save_paths = 48"})
    study = load(path)
    results = run(study)
    paths = results.paths
    model = quadgen.load(airframe=study.airframe)
    setpoint = flights.plan(study).controller.x_ref
    flown = ClosedLoop(paths["x"], paths["u"], paths["saturated"], np.full(48, -1), study.dt)
    metrics = reduced(model, flown, setpoint, 0.05)
    position = model.metadata.NAMES["x"].index("q1")
    start = np.linalg.norm(paths["x"][:, 0, position:position + 3] - setpoint[position:position + 3], axis=1)
    success = ((metrics.settling_time <= 3.0) & (metrics.max_position_error <= 1.5 * start)
               & (metrics.max_attitude_error <= 0.6))
    columns = results.columns
    assert columns["success"].tolist() == success.tolist()
    assert 0 < success.sum() < 48
    settled = metrics.settling_time[np.isfinite(metrics.settling_time)]
    summary = results.summary
    assert summary.settled == settled.size
    for key, value in order_statistics(settled).items():
        assert summary.settling[key] == pytest.approx(value, abs=1e-12), key
    from quadgen.study.summary import table

    text = table(summary)
    assert (f"\nsettled into 0.05 m: {settled.size} / 48 = {100 * settled.size / 48:.2f} %; time to settle p5 "
            in text)
    assert "\na success: settled into 0.05 m by 3 s, never beyond 1.5× the start's distance" in text


@pytest.mark.parametrize("collect", [0, 50, quantiles.COLLECT])
def test_radix_selection_finds_the_order_statistics_of_chunks(monkeypatch, collect):
    """Ranks among chunks of normal, exponential, tied, infinite, NaN and tiny negative values, and
    of values that differ in their last bit alone, against np.sort of them all. COLLECT 0 takes
    every rank through the six histogram passes, 50 gathers some, the default most."""
    monkeypatch.setattr(quantiles, "COLLECT", collect)
    rng = np.random.default_rng(1)
    step = np.nextafter(1.2345, 2.0) - 1.2345
    makers = [lambda n: rng.normal(size=n), lambda n: rng.exponential(size=n), lambda n: np.round(rng.normal(size=n), 1),
              lambda n: np.where(rng.random(n) < 0.4, np.inf, rng.random(n)),
              lambda n: np.where(rng.random(n) < 0.2, np.nan, -rng.random(n) * 1e-300),
              lambda n: 1.2345 + step * rng.integers(0, 3, n)]
    for trial in range(24):
        n = int(rng.integers(1, 3000))
        values = makers[trial % len(makers)](n)
        parts = np.array_split(values, int(rng.integers(1, 20)))
        known = np.sort(values[~np.isnan(values)])
        ranks = sorted(set(rng.integers(0, known.size, 5).tolist()) | {0, known.size - 1})
        found = quantiles.select(lambda: ({"v": part} for part in parts), {"v": ranks})["v"]
        assert found == [float(known[r]) for r in ranks], trial
