"""PNG figures of PR and ROC curves (matplotlib, Agg canvas, deterministic output).

The figures are drawn on a bare :class:`matplotlib.figure.Figure` with an Agg canvas,
so no pyplot state or interactive backend is involved, and written without software or
date metadata: the same inputs give the same bytes.
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from models.atomic_write import write_bytes_atomic


def figure(ncols: int = 1, size: tuple[float, float] = (6.0, 4.5), nrows: int = 1):
    """A figure of ``nrows`` x ``ncols`` axes on an Agg canvas: ``(fig, [axes...])``, the
    axes row by row."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=100)
    FigureCanvasAgg(fig)
    return fig, [fig.add_subplot(nrows, ncols, i + 1) for i in range(nrows * ncols)]


def _figure():
    fig, axes = figure()
    return fig, axes[0]


def save_png(fig, path) -> Path:
    """Write the figure as PNG without metadata (same figure, same bytes)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    return write_bytes_atomic(Path(path), buf.getvalue())


def _fmt(ap) -> str:
    return "n/a" if ap is None else f"{ap:.3f}"


def plot_pr_curves(report: Mapping, path, title: str | None = None, views: bool = False) -> Path:
    """Plot one precision-recall curve per class of an :func:`evaluate_detections` report.

    With ``views=True`` the per-view curves are drawn as well (dashed). Returns the path.
    """
    fig, ax = _figure()
    for label, entry in report.get("classes", {}).items():
        rec = np.r_[0.0, entry.get("recall", [])]
        prec = np.r_[1.0, entry.get("precision", [])]
        (line,) = ax.plot(rec, prec, label=f"{label} (AP {_fmt(entry.get('ap'))})")
        if views:
            for v, ventry in entry.get("views", {}).items():
                ax.plot(
                    np.r_[0.0, ventry.get("recall", [])],
                    np.r_[1.0, ventry.get("precision", [])],
                    linestyle="--",
                    color=line.get_color(),
                    alpha=0.6,
                    label=f"{label} view {v} (AP {_fmt(ventry.get('ap'))})",
                )
    ax.set_xlim(0.0, 1.0)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    m = report.get("map")
    ax.set_title(title or f"Precision-recall (mAP {_fmt(m)})")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="lower left", fontsize="small")
    fig.tight_layout()
    return save_png(fig, path)


def plot_roc_curves(
    curves: Mapping[str, tuple],
    path,
    xlim: tuple[float, float] | None = None,
    ylim: tuple[float, float] | None = None,
    title: str = "ROC",
) -> Path:
    """Plot ROC curves ``{name: (fpr, tpr, auc)}`` (the paper zooms with ``xlim``)."""
    fig, ax = _figure()
    for name, (fpr, tpr, area) in curves.items():
        ax.plot(np.asarray(fpr), np.asarray(tpr), label=f"{name} (AUC {_fmt(area)})")
    ax.plot([0.0, 1.0], [0.0, 1.0], color="0.7", linestyle=":", linewidth=1)
    ax.set_xlim(*(xlim or (0.0, 1.0)))
    ax.set_ylim(*(ylim or (0.0, 1.02)))
    ax.set_xlabel("false positive rate")
    ax.set_ylabel("true positive rate")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if curves:
        ax.legend(loc="lower right", fontsize="small")
    fig.tight_layout()
    return save_png(fig, path)
