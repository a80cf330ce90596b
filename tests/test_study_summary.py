"""A finished study's summary and report: the Wilson interval, the percentiles, the worst flights,
the text and Markdown tables, and the report's files. References are computed here, independently:
the interval from its quadratic, percentiles as order statistics of a sorted copy."""

import math
import os
import re
import sys
from fractions import Fraction

import numpy as np
import pytest

from quadgen.control.metrics import NAMES, UNITS
from quadgen.study.summary import Summary, markdown, summarize, table, wilson

Z = 1.959963984540054
PNG = b"\x89PNG\r\n\x1a\n"


def study(n: int, seed: int = 1) -> dict[str, np.ndarray]:
    """Results shaped like a study's: mass, thrust constant and start yaw varied, a bias constant;
    the position error grows with the mass error, and a flight fails past the 0.6 m bound."""
    rng = np.random.default_rng(seed)
    m = 0.033 * (1 + rng.uniform(-0.1, 0.1, n))
    position = 0.05 + 8.0 * np.abs(m - 0.033) / 0.033 * rng.uniform(0.5, 1.0, n)
    results = {"flight": rng.permutation(n).astype(np.int64), "p.m": m, "p.k_f": 2e-8 * (1 + rng.normal(0, 0.05, n)),
               "start.theta3": rng.normal(0, 0.1, n), "bias.u4": np.zeros(n),
               "max_position_error": position, "max_attitude_error": 0.3 * position,
               "final_position_error": 0.1 * position,
               "settling_time": np.where(position > 0.5, math.inf, 4 * position), "saturation_time": np.round(position, 2), "stopped": np.full(n, -1, dtype=np.int64)}
    results["success"] = results["max_position_error"] <= 0.6
    return results


# -- the interval ---------------------------------------------------------------------------------

def wilson_roots(k: int, n: int) -> tuple[float, float]:
    """The p that solve (p̂ − p)² = z² p (1 − p) / n, as a polynomial in p:
    (1 + z²/n) p² − (2 p̂ + z²/n) p + p̂² = 0."""
    rate, c = k / n, Z * Z / n
    roots = np.sort(np.roots([1 + c, -(2 * rate + c), rate * rate]).real)
    return float(roots[0]), float(roots[-1])


@pytest.mark.parametrize("k, n", [(0, 1), (1, 1), (0, 10), (10, 10), (3, 10), (1, 7), (500, 1000), (987, 1000),
                                  (999_999, 1_000_000)])
def test_wilson_is_the_root_pair_of_its_quadratic(k, n):
    lower, upper = wilson(k, n)
    expected = wilson_roots(k, n)
    assert lower == pytest.approx(expected[0], abs=1e-7) and upper == pytest.approx(expected[1], abs=1e-7)
    assert 0.0 <= lower <= k / n <= upper <= 1.0
    assert (lower == 0.0) == (k == 0) and (upper == 1.0) == (k == n)  # exact at the ends, not rounded past them


def test_wilson_half_width_for_an_even_thousand_is_about_three_percent():
    lower, upper = wilson(500, 1000)
    assert upper - 0.5 == pytest.approx(0.5 - lower, abs=1e-12)
    assert upper - 0.5 == pytest.approx(Z * math.sqrt(0.25 / 1000), rel=0.01)  # 3.1 %


def test_wilson_covers_the_true_rate_about_95_percent_of_the_time():
    rng = np.random.default_rng(7)
    n, rate = 200, 0.3
    hits = [lower <= rate <= upper for lower, upper in (wilson(int(k), n) for k in rng.binomial(n, rate, 4000))]
    assert 0.93 < np.mean(hits) < 0.97


def test_rate_and_interval_of_a_study_and_of_no_flights():
    results = study(1000)
    summary = summarize(results, ("p.m",))
    k = int(results["success"].sum())
    assert 0 < k < 1000 and (summary.flights, summary.successes) == (1000, k)
    assert summary.rate == k / 1000 and summary.interval == pytest.approx(wilson_roots(k, 1000), abs=1e-7)
    empty = summarize({name: values[:0] for name, values in results.items()})
    assert (empty.flights, empty.successes, empty.interval) == (0, 0, (0.0, 1.0)) and math.isnan(empty.rate)
    assert all(math.isnan(value) for value in empty.percentiles["max_position_error"].values())
    assert empty.worst == ()


# -- percentiles ----------------------------------------------------------------------------------

def order_statistic(values: np.ndarray, q: str) -> float:
    """The smallest value with at least a fraction q of the values at or below it (q exact, as a decimal)."""
    ordered = np.sort(values)
    return float(ordered[max(math.ceil(Fraction(q) * len(ordered)), 1) - 1])


def test_percentiles_are_order_statistics_inf_kept_nan_counted():
    n = 997  # prime: no q × n lands on an integer, where rounding could pick a neighbour
    results = study(n, seed=3)
    settling = results["settling_time"]
    settling[:] = np.random.default_rng(4).exponential(1.0, n)
    settling[:25] = math.inf  # 2.5 %: p99 and the max are inf, p95 is not
    results["final_position_error"][[5, 50, 500]] = math.nan
    summary = summarize(results)
    for name in NAMES:
        values = results[name][~np.isnan(results[name])]
        expected = {key: order_statistic(values, q) for key, q in (("p5", "0.05"), ("p50", "0.5"), ("p95", "0.95"),
                                                                   ("p99", "0.99"))}
        assert summary.percentiles[name] == {**expected, "max": float(np.sort(values)[-1])}, name
    assert summary.percentiles["settling_time"]["p99"] == math.inf and math.isfinite(
        summary.percentiles["settling_time"]["p95"])
    assert not any(math.isnan(value) for value in summary.percentiles["final_position_error"].values())
    assert summary.nan == {name: 3 if name == "final_position_error" else 0 for name in NAMES}


# -- the worst flights ----------------------------------------------------------------------------

def test_worst_flights_stopped_then_diverged_then_failures_by_error_then_successes():
    results = {"flight": np.array([10, 11, 12, 13, 14, 15, 16, 17]),
               "stopped": np.array([-1, -1, 40, -1, -1, 7, -1, -1]),
               "success": np.array([True, False, False, False, True, False, False, True])}
    error = np.array([0.1, 0.9, 0.2, np.nan, 0.5, 0.3, 0.7, 0.05])
    for k, name in enumerate(NAMES):
        results[name] = error * (k + 1)
    # Two stopped (0.3 m beats 0.2 m), one diverged, two failures (0.9 then 0.7), successes by error.
    summary = summarize(results, worst=7)
    assert [flight["flight"] for flight in summary.worst] == [15, 12, 13, 11, 16, 14, 10]
    first = summary.worst[0]
    assert set(first) == {"flight", "success", "stopped", *NAMES}
    assert (first["stopped"], first["success"], first["settling_time"]) == (7, False, pytest.approx(0.3 * 4))
    assert [flight["flight"] for flight in summarize(results, worst=2).worst] == [15, 12]
    assert len(summarize(results, worst=20).worst) == 8
    # A NaN metric ranks a failure as diverged, not a success: failures come first.
    results["settling_time"][0] = math.nan
    assert [flight["flight"] for flight in summarize(results, worst=6).worst] == [15, 12, 13, 11, 16, 14]


def test_worst_ties_go_to_the_lower_flight_label():
    results = study(50)
    results["max_position_error"][:] = 1.0
    results["success"][:] = False
    labels = [flight["flight"] for flight in summarize(results, worst=3).worst]
    assert labels == [0, 1, 2]


def test_missing_or_misshapen_arrays_are_named():
    results = study(10)
    with pytest.raises(KeyError, match="'p.l'"):
        summarize(results, ("p.l",))
    results["settling_time"] = results["settling_time"][:5]
    with pytest.raises(ValueError, match=r"results\['settling_time'\].*\(5,\)"):
        summarize(results)


# -- text -----------------------------------------------------------------------------------------

SUCCESS = re.compile(r"success (\d+) / (\d+) = ([\d.]+) % \(95 % CI ([\d.]+) – ([\d.]+) %\)")


def check_numbers(summary: Summary, success: re.Match, metric_rows: dict[str, list[str]],
                  worst_rows: list[list[str]]) -> None:
    """The numbers read back from a table, against the summary, to the digits shown."""
    k, n, rate, lower, upper = success.groups()
    assert (int(k), int(n)) == (summary.successes, summary.flights)
    for shown, value in ((rate, summary.rate), (lower, summary.interval[0]), (upper, summary.interval[1])):
        assert float(shown) == pytest.approx(100 * value, abs=0.005)
    for name in NAMES:
        unit, *percentiles, nan = metric_rows[name]
        assert unit == UNITS[name] and int(nan) == summary.nan[name]
        expected = [summary.percentiles[name][key] for key in ("p5", "p50", "p95", "p99", "max")]
        assert [float(cell) for cell in percentiles] == pytest.approx(expected, rel=1e-4)
    assert [int(row[0]) for row in worst_rows] == [flight["flight"] for flight in summary.worst]
    for row, flight in zip(worst_rows, summary.worst):
        assert row[1] == ("yes" if flight["success"] else "no") and int(row[2]) == flight["stopped"]
        assert [float(cell) for cell in row[3:]] == pytest.approx([flight[name] for name in NAMES], rel=1e-4,
                                                                   nan_ok=True)


def reported_study():
    results = study(1000, seed=5)
    results["settling_time"][0] = math.nan
    results["stopped"][1], results["success"][1] = 12, False
    return summarize(results, ("p.m", "p.k_f"), worst=4)


def test_table_reads_back_as_the_summary():
    summary = reported_study()
    text = table(summary, title="crazyflie mass")
    lines = text.splitlines()
    assert lines[0] == "crazyflie mass"
    assert "varied: p.m, p.k_f" in text
    metric_rows = {line.split()[0]: line.split()[1:] for line in lines if line.split()[:1] and line.split()[0] in NAMES}
    start = lines.index("worst flights") + 2  # the header after the heading
    worst_rows = [line.split() for line in lines[start:start + len(summary.worst)]]
    check_numbers(summary, SUCCESS.search(text), metric_rows, worst_rows)
    header = lines[start - 1]
    assert all(f"{name} ({UNITS[name]})" in header for name in NAMES)
    # Aligned: each number column ends where its header does.
    for line in lines[start:start + len(summary.worst)]:
        assert len(line) == len(header)


def test_markdown_reads_back_as_the_summary_and_links_its_images():
    summary = reported_study()
    text = markdown(summary, title="crazyflie mass", images=["histograms.png", "failures.png"])
    assert text.startswith("# crazyflie mass\n")
    rows = [[cell.strip() for cell in line.strip("|").split("|")] for line in text.splitlines() if line.startswith("|")]
    metric_rows = {row[0]: row[1:] for row in rows if row[0] in NAMES}
    worst_rows = [row for row in rows if row[0].isdigit()]
    check_numbers(summary, SUCCESS.search(text), metric_rows, worst_rows)
    assert re.findall(r"!\[[^]]*\]\(([^)]+)\)", text) == ["histograms.png", "failures.png"]


# -- the report -----------------------------------------------------------------------------------

def drives_failure(n: int = 4000) -> dict[str, np.ndarray]:
    """Failure exactly when the mass exceeds 0.035 kg, or the start yaw is far out to one side (a
    point-biserial correlation sees a one-sided, not a symmetric, association) and a coin says so;
    the thrust constant has nothing to do with it."""
    results = study(n, seed=11)
    rng = np.random.default_rng(12)
    far = (results["start.theta3"] > 0.12) & (rng.uniform(size=n) < 0.5)
    results["success"] = ~((results["p.m"] > 0.035) | far)
    return results


def test_failure_axes_picks_what_drives_failure():
    from quadgen.study.report import failure_axes, point_biserial

    results = drives_failure()
    failed = (~results["success"]).astype(float)
    # The construction does what it says: yaw is weakly associated, the thrust constant not at all.
    weak, none = abs(point_biserial(results["start.theta3"], failed)), abs(point_biserial(results["p.k_f"], failed))
    assert abs(point_biserial(results["p.m"], failed)) > 2 * weak and weak > 3 * none
    assert failure_axes(results, ("p.k_f", "start.theta3", "p.m")) == ("p.m", "start.theta3")
    assert failure_axes(results, ("p.k_f",)) == ("p.k_f", "max_position_error")
    assert failure_axes(results, ()) == ()
    results["success"][:] = True  # nothing is associated with no failures: the names decide
    assert failure_axes(results, ("start.theta3", "p.m", "p.k_f")) == ("p.k_f", "p.m")


def test_point_biserial_is_pearsons_r_against_the_indicator():
    from quadgen.study.report import point_biserial

    results = drives_failure(500)
    failed = ~results["success"]
    x = results["p.m"]
    # The textbook form: (M1 − M0) / s_n √(n1 n0 / n²).
    n1, n0 = failed.sum(), (~failed).sum()
    expected = (x[failed].mean() - x[~failed].mean()) / x.std() * math.sqrt(n1 * n0 / len(x) ** 2)
    assert point_biserial(x, failed.astype(float)) == pytest.approx(expected, rel=1e-10)
    assert point_biserial(np.ones(500), failed.astype(float)) == 0.0


@pytest.fixture
def matplotlib():
    return pytest.importorskip("matplotlib")


def test_write_report_writes_two_figures_and_the_summary_that_links_them(tmp_path, matplotlib):
    from quadgen.study.report import write_report

    results = drives_failure()
    results["settling_time"][:3] = math.nan
    summary = summarize(results, ("p.m", "p.k_f", "start.theta3"))
    paths = write_report(tmp_path, results, summary, title="mass $and yaw")  # a $ is not TeX here
    assert paths == [tmp_path / "histograms.png", tmp_path / "failures.png", tmp_path / "summary.md"]
    assert sorted(os.listdir(tmp_path)) == ["failures.png", "histograms.png", "summary.md"]  # no temporaries left
    for path in paths[:2]:
        data = path.read_bytes()
        assert data.startswith(PNG) and len(data) > 1024
    text = paths[2].read_text(encoding="utf-8")
    assert text == markdown(summary, "mass $and yaw", images=["histograms.png", "failures.png"])


def test_write_report_without_varied_quantities_has_no_scatter(tmp_path, matplotlib):
    from quadgen.study.report import write_report

    results = study(200)
    summary = summarize(results)
    assert write_report(tmp_path, results, summary) == [tmp_path / "histograms.png", tmp_path / "summary.md"]
    assert "failures.png" not in (tmp_path / "summary.md").read_text(encoding="utf-8")


def test_write_report_replaces_a_report_whole(tmp_path, matplotlib):
    from quadgen.study.report import write_report

    (tmp_path / "summary.md").write_text("an old report\n")
    results = study(100)
    write_report(tmp_path, results, summarize(results, ("p.m",)))
    assert (tmp_path / "summary.md").read_text(encoding="utf-8").startswith("success ")


def test_write_report_without_matplotlib_says_how_to_get_it(tmp_path, monkeypatch):
    from quadgen.study.report import write_report

    monkeypatch.setitem(sys.modules, "matplotlib", None)  # what `import matplotlib` finds when it is absent
    results = study(10)
    with pytest.raises(ModuleNotFoundError, match=re.escape("pip install 'quadgen[study]'")):
        write_report(tmp_path, results, summarize(results))
    assert os.listdir(tmp_path) == []
