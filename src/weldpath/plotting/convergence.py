"""Convergence curves: a value per iteration for one or more series (paper Figures 7 and 11)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from weldpath.plotting.style import save

#: Line colours for successive series.
SERIES_COLORS = ("#1f4fd1", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b")


def plot_convergence(
    series: Mapping[str, Sequence[float]],
    path: str | os.PathLike[str],
    title: str = "",
    xlabel: str = "iteration",
    ylabel: str = "path length (mm)",
) -> None:
    """Draw each series against its 1-based iteration number and save to ``path`` atomically.

    Non-finite values (``inf`` when no ant arrived in an iteration, ``nan``) are left out as
    gaps and counted in the legend, so a series that is infinite at the start still plots.
    """
    fig = Figure(figsize=(7.0, 4.2), dpi=110)
    ax = fig.subplots()
    plotted = False
    for n, (name, values) in enumerate(series.items()):
        y = np.asarray(list(values), dtype=np.float64)
        x = np.arange(1, y.size + 1)
        bad = ~np.isfinite(y)
        label = name if not bad.any() else f"{name} ({int(bad.sum())} iterations without a value)"
        y = np.where(bad, np.nan, y)
        if np.isfinite(y).any():
            plotted = True
        color = SERIES_COLORS[n % len(SERIES_COLORS)]
        ax.plot(
            x, y, color=color, lw=1.6, label=label, marker="o" if y.size <= 60 else None, ms=2.5
        )
    if not plotted:
        ax.text(0.5, 0.5, "no finite values", transform=ax.transAxes, ha="center", va="center")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    if series:
        ax.legend(fontsize=8)
    save(fig, path)
