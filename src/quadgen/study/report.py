"""A finished study's report, written into a folder: histograms of its metrics (histograms.png),
a scatter of its failure region (failures.png) and its summary with both (summary.md).

Needs matplotlib (`pip install 'quadgen[study]'`), imported when a report is written. Figures are
`matplotlib.figure.Figure`s on the Agg canvas, never pyplot's global state, so that reports may be
written from several threads at once; each file is written beside its place and renamed over it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

import numpy as np

from quadgen.control.metrics import NAMES, UNITS
from quadgen.study.replaced import replaced
from quadgen.study.summary import Summary, markdown

SIZE, DPI = (12.0, 7.0), 100  # fixed, so that reports of different studies compare side by side
COLOURS = {"success": "tab:blue", "failure": "tab:red"}
BINS = 40
# A scatter of more points than this is a blot that takes minutes to draw: evenly spaced flights
# of each kind are shown (flights are drawn at random, so spacing is sampling).
POINTS = 20_000


def _figure():
    """A new figure of the fixed size on its own Agg canvas."""
    try:
        import matplotlib  # noqa: F401  (first, alone: what is missing is matplotlib, not a part of it)
    except ModuleNotFoundError:
        raise ModuleNotFoundError("the study's report needs matplotlib: pip install 'quadgen[study]'",
                                  name="matplotlib") from None
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=SIZE, dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def _png(path: Path, figure) -> Path:
    return replaced(path, lambda file: figure.savefig(file, format="png"))


def _failed(results: Mapping[str, np.ndarray]) -> np.ndarray:
    return ~np.asarray(results["success"], dtype=bool)


def point_biserial(values: np.ndarray, failed: np.ndarray) -> float:
    """The correlation of a quantity with the failure indicator (Pearson's r against 0/1);
    0 where it is undefined (a constant quantity, or no failures, or no successes)."""
    x = np.asarray(values, dtype=np.float64) - np.mean(values)
    y = failed - np.mean(failed)
    scale = math.sqrt(float(np.dot(x, x)) * float(np.dot(y, y)))
    return float(np.dot(x, y)) / scale if scale > 0 else 0.0


def failure_axes(results: Mapping[str, np.ndarray], varied: tuple[str, ...]) -> tuple[str, ...]:
    """The axes of the failure scatter: the two varied quantities most associated with failure
    (largest |point-biserial correlation|, ties by name), the most on x; with one varied quantity,
    it against max_position_error; with none, no scatter: ()."""
    if len(varied) < 2:
        return (varied[0], "max_position_error") if varied else ()
    failed = _failed(results).astype(np.float64)
    strength = {name: abs(point_biserial(results[name], failed)) for name in varied}
    return tuple(sorted(varied, key=lambda name: (-strength[name], name))[:2])


def _label(name: str) -> str:
    return f"{name} ({UNITS[name]})" if name in UNITS else name


def _histograms(figure, results: Mapping[str, np.ndarray], title: str) -> None:
    """One panel per metric: its finite values, successes and failures stacked, a log count axis
    so that a few failures show beside thousands of successes."""
    failed = _failed(results)
    columns = math.ceil(len(NAMES) / 2)
    for k, name in enumerate(NAMES):
        axes = figure.add_subplot(2, columns, k + 1)
        values = np.asarray(results[name], dtype=np.float64)
        finite = np.isfinite(values)
        if finite.any():
            edges = np.histogram_bin_edges(values[finite], bins=BINS)
            axes.hist([values[finite & ~failed], values[finite & failed]], bins=edges, stacked=True,
                      color=[COLOURS["success"], COLOURS["failure"]], label=["success", "failure"])
            axes.set_yscale("log")
            axes.legend(loc="upper right")
        infinite, nan = int(np.count_nonzero(np.isinf(values))), int(np.count_nonzero(np.isnan(values)))
        axes.set_title(f"{name}\n(not shown: {infinite} inf, {nan} NaN)", fontsize="medium")
        axes.set(xlabel=_label(name), ylabel="flights")
        axes.grid(alpha=0.3)
    if title:
        figure.suptitle(title, parse_math=False)


def _evenly(index: np.ndarray, limit: int) -> np.ndarray:
    return index if index.size <= limit else index[np.linspace(0, index.size - 1, limit).astype(np.int64)]


def _scatter(figure, results: Mapping[str, np.ndarray], axes_names: tuple[str, str], title: str) -> None:
    """The flights on the two axes, failures drawn over successes."""
    axes = figure.add_subplot(1, 1, 1)
    failed = _failed(results)
    x, y = (np.asarray(results[name], dtype=np.float64) for name in axes_names)
    for kind, index, marker in (("success", np.flatnonzero(~failed), "."), ("failure", np.flatnonzero(failed), "x")):
        shown = _evenly(index, POINTS)
        sampled = f", {shown.size} shown" if shown.size < index.size else ""
        axes.scatter(x[shown], y[shown], s=12, marker=marker, color=COLOURS[kind],
                     label=f"{kind} ({index.size}{sampled})")
    axes.set(xlabel=_label(axes_names[0]), ylabel=_label(axes_names[1]))
    axes.legend(loc="best")
    axes.grid(alpha=0.3)
    figure.suptitle(f"{title + ': ' if title else ''}failure region", parse_math=False)


def write_report(out: Path, results: Mapping[str, np.ndarray], summary: Summary, title: str = "",
                 worst_note: str = "") -> list[Path]:
    """Write histograms.png, failures.png (when the study varied something) and summary.md into the
    folder `out`, each replaced whole. Returns the paths written."""
    out = Path(out)
    histograms = _figure()
    _histograms(histograms, results, title)
    written = [_png(out / "histograms.png", histograms)]
    axes_names = failure_axes(results, summary.varied)
    if axes_names:
        scatter = _figure()
        _scatter(scatter, results, axes_names, title)
        written.append(_png(out / "failures.png", scatter))
    text = markdown(summary, title, images=[path.name for path in written], worst_note=worst_note)
    written.append(replaced(out / "summary.md", lambda file: file.write(text.encode("utf-8"))))
    return written
