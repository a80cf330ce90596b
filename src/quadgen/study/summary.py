"""What a finished study says: its success rate with a 95 % interval, each metric's percentiles,
and its worst flights, as a `Summary` and as text (`table` for the terminal, `markdown` for a report).

A study's results are arrays (N,), one entry per flight: "flight" (the flight's label), the drawn
quantities ("p.m", "start.q1", "bias.u4" …), the metrics of `quadgen.control.metrics.NAMES`,
"stopped" (the state where the flight met gimbal lock, −1: none) and "success". Every reduction is
a pass over the arrays (quantiles by partition, the worst flights by selection), never a sort of
all N flights, so that a summary of a billion flights costs a few passes over its arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from quadgen.control.metrics import NAMES, UNITS

Z = 1.959963984540054  # the standard normal's 97.5 % quantile: a two-sided 95 % interval
PERCENTILES = {"p5": 0.05, "p50": 0.50, "p95": 0.95, "p99": 0.99}
COLUMNS = (*PERCENTILES, "max")  # the keys of each metric's percentiles, in the order shown


@dataclass(frozen=True)
class Summary:
    """A study reduced: counts, the success rate and its Wilson interval, each metric's percentiles
    (of the flights where it is not NaN; inf counts as a value), how many flights each metric was
    NaN on, the worst flights (each a dict of "flight", "success", "stopped" and every metric), and
    the names of the quantities the study varied."""

    flights: int
    successes: int
    rate: float
    interval: tuple[float, float]
    percentiles: dict[str, dict[str, float]]
    nan: dict[str, int]
    worst: tuple[dict, ...]
    varied: tuple[str, ...]


def wilson(successes: int, flights: int, z: float = Z) -> tuple[float, float]:
    """The Wilson score interval of a success rate, the roots of (p̂ − p)² = z² p (1 − p) / n:
    (2k + z² ∓ z √(z² + 4k(n − k)/n)) / 2(n + z²). No flights say nothing: (0, 1)."""
    if flights == 0:
        return 0.0, 1.0
    k, n = successes, flights
    centre, half = 2 * k + z * z, z * math.sqrt(z * z + 4 * k * (n - k) / n)
    # At k = 0 (k = n) a bound is 0 (1) exactly; the formula leaves rounding there.
    lower = 0.0 if k == 0 else (centre - half) / (2 * (n + z * z))
    upper = 1.0 if k == n else (centre + half) / (2 * (n + z * z))
    return lower, upper


def percentiles(values: np.ndarray) -> dict[str, float]:
    """p5 … p99 as order statistics (inverted CDF, so that inf flights give inf, not NaN) and the max;
    NaN for each when there are no values."""
    if values.size == 0:
        return {key: math.nan for key in COLUMNS}
    quantiles = np.quantile(values, list(PERCENTILES.values()), method="inverted_cdf")
    return {**dict(zip(PERCENTILES, map(float, quantiles))), "max": float(np.max(values))}


def _checked(results: Mapping[str, np.ndarray], varied: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The arrays the summary reads, once each is there with shape (N,)."""
    needed = ("flight", "success", "stopped", *NAMES, *varied)
    missing = [name for name in needed if name not in results]
    if missing:
        raise KeyError(f"summarize: results lack {', '.join(map(repr, missing))}; they have "
                       f"{', '.join(map(repr, results)) or 'nothing'}")
    arrays = {name: np.asarray(results[name]) for name in needed}
    flights = arrays["flight"].shape
    for name, array in arrays.items():
        if array.ndim != 1 or array.shape != flights:
            raise ValueError(f"summarize: results[{name!r}] must have shape (N,) like results['flight'] "
                             f"{flights}, got {array.shape}")
    return arrays


def _tiers(results: Mapping[str, np.ndarray]) -> np.ndarray:
    """Each flight's place in the ranking of the worst: 0 stopped (a failure by definition),
    1 a failure that diverged (a NaN metric), 2 another failure, 3 a success."""
    failed = ~results["success"].astype(bool)
    diverged = np.zeros(len(failed), dtype=bool)
    for name in NAMES:
        diverged |= np.isnan(results[name])
    return np.select([results["stopped"] >= 0, failed & diverged, failed], [0, 1, 2], 3)


def _worst(results: Mapping[str, np.ndarray], count: int) -> list[int]:
    """The indices of the `count` worst flights: by tier, then by max_position_error descending
    (NaN last), then by flight label."""
    tiers = _tiers(results)
    error = np.nan_to_num(results["max_position_error"], nan=-math.inf)
    chosen: list[int] = []
    for tier in range(4):
        need = count - len(chosen)
        if need <= 0:
            break
        index = np.flatnonzero(tiers == tier)
        key = -error[index]
        if index.size > need:
            # Keep every flight tied with the need-th too, so that the labels decide among ties.
            cut = np.partition(key, need - 1)[need - 1]
            index, key = index[key <= cut], key[key <= cut]
        chosen += index[np.lexsort((results["flight"][index], key))][:need].tolist()
    return chosen


def _flight(results: Mapping[str, np.ndarray], i: int) -> dict:
    return {"flight": int(results["flight"][i]), "success": bool(results["success"][i]),
            "stopped": int(results["stopped"][i]), **{name: float(results[name][i]) for name in NAMES}}


def summarize(results: Mapping[str, np.ndarray], varied: Iterable[str] = (), worst: int = 5) -> Summary:
    """The `Summary` of a study's results (arrays (N,) by name) that varied the quantities `varied`,
    keeping its `worst` worst flights: stopped ones first, then diverged ones, then the other
    failures, each by max_position_error descending, then successes the same way."""
    varied = tuple(varied)
    results = _checked(results, varied)
    flights = len(results["flight"])
    successes = int(np.count_nonzero(results["success"]))
    known = {name: results[name][~np.isnan(results[name])] for name in NAMES}  # inf is known: kept
    return Summary(flights=flights, successes=successes, rate=successes / flights if flights else math.nan,
                   interval=wilson(successes, flights),
                   percentiles={name: percentiles(values) for name, values in known.items()},
                   nan={name: flights - known[name].size for name in NAMES},
                   worst=tuple(_flight(results, i) for i in _worst(results, worst)), varied=varied)


def _number(value: float) -> str:
    return f"{value:.5g}"


def success_line(summary: Summary) -> str:
    """'success k / n = r % (95 % CI lower – upper %)'."""
    lower, upper = summary.interval
    return (f"success {summary.successes} / {summary.flights} = {100 * summary.rate:.2f} % "
            f"(95 % CI {100 * lower:.2f} – {100 * upper:.2f} %)")


# A table: its header, its rows, and how many leading columns are words (left-aligned) before the numbers.
Table = tuple[tuple[str, ...], list[tuple[str, ...]], int]


def _metric_rows(summary: Summary) -> Table:
    """The metrics' table: per metric its name, unit, percentiles and how many flights it was NaN on."""
    header = ("metric", "unit", *COLUMNS, "NaN")
    rows = [(name, UNITS[name], *(_number(summary.percentiles[name][key]) for key in COLUMNS), str(summary.nan[name]))
            for name in NAMES]
    return header, rows, 2


def _worst_rows(summary: Summary) -> Table:
    """The worst flights' table: a row per flight, the metrics' headers with their units."""
    header = ("flight", "success", "stopped", *(f"{name} ({UNITS[name]})" for name in NAMES))
    rows = [(str(flight["flight"]), "yes" if flight["success"] else "no", str(flight["stopped"]),
             *(_number(flight[name]) for name in NAMES)) for flight in summary.worst]
    return header, rows, 0


def _aligned(header: tuple[str, ...], rows: list[tuple[str, ...]], words: int) -> list[str]:
    """Columns as wide as their widest cell, words left-aligned, numbers right."""
    widths = [max(len(cell) for cell in column) for column in zip(header, *rows)]
    return ["  ".join(cell.ljust(width) if i < words else cell.rjust(width)
                      for i, (cell, width) in enumerate(zip(row, widths))).rstrip() for row in (header, *rows)]


def table(summary: Summary, title: str = "") -> str:
    """The summary as plain text for a terminal: the success rate, the metrics' percentiles, the
    worst flights."""
    lines = [title, "=" * len(title)] if title else []
    lines.append(success_line(summary))
    if summary.varied:
        lines.append(f"varied: {', '.join(summary.varied)}")
    lines += ["", *_aligned(*_metric_rows(summary))]
    if summary.worst:
        lines += ["", "worst flights", *_aligned(*_worst_rows(summary))]
    return "\n".join(lines) + "\n"


def _markdown_table(header: tuple[str, ...], rows: list[tuple[str, ...]], words: int) -> list[str]:
    """A Markdown table, words left-aligned, numbers right."""
    rule = ("---" if i < words else "---:" for i in range(len(header)))
    return [f"| {' | '.join(header)} |", f"| {' | '.join(rule)} |", *(f"| {' | '.join(row)} |" for row in rows)]


def markdown(summary: Summary, title: str = "", images: Iterable[str | Path] = (), worst_note: str = "") -> str:
    """The summary as Markdown: the same content as `table` (`worst_note` a paragraph after the
    worst flights), then each of `images` (names relative to the Markdown file) as an image."""
    lines = [f"# {title}", ""] if title else []
    lines.append(success_line(summary))
    if summary.varied:
        lines += ["", f"Varied: {', '.join(f'`{name}`' for name in summary.varied)}"]
    lines += ["", "## Metrics", "", *_markdown_table(*_metric_rows(summary))]
    if summary.worst:
        lines += ["", "## Worst flights", "", *_markdown_table(*_worst_rows(summary))]
        if worst_note:
            lines += ["", worst_note]
    for image in map(Path, images):
        lines += ["", f"![{image.stem}]({image.as_posix()})"]
    return "\n".join(lines) + "\n"
