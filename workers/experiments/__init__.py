"""Experiments: each reproduces a figure or table (or checks the simulator against real
data) as a plain function ``run(out_dir, reduced) -> dict`` that writes its figures and
a ``NAME.json`` into ``out_dir``. ``scandet experiment NAME --out DIR`` runs one."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path


def _realism(out_dir: Path, reduced: bool) -> dict:
    from workers.experiments.realism import run

    return run(out_dir, reduced)


def _fig4b(out_dir: Path, reduced: bool) -> dict:
    from workers.experiments.fig4b import run

    return run(out_dir, reduced)


def _table1(out_dir: Path, reduced: bool) -> dict:
    from workers.experiments.tables import run_table1

    return run_table1(out_dir, reduced)


def _table2(out_dir: Path, reduced: bool) -> dict:
    from workers.experiments.tables import run_table2

    return run_table2(out_dir, reduced)


def _detection(name: str) -> Callable[[Path, bool], dict]:
    def run(out_dir: Path, reduced: bool) -> dict:
        from workers.experiments import detection

        return getattr(detection, f"run_{name}")(out_dir, reduced)

    return run


def _reclassify(name: str) -> Callable[[Path, bool], dict]:
    def run(out_dir: Path, reduced: bool) -> dict:
        from workers.experiments import reclassify

        return getattr(reclassify, f"run_{name}")(out_dir, reduced)

    return run


def _foreground(out_dir: Path, reduced: bool) -> dict:
    from workers.experiments.foreground import run

    return run(out_dir, reduced)


def _segmentation(out_dir: Path, reduced: bool) -> dict:
    from workers.experiments.segmentation import run

    return run(out_dir, reduced)


def _fusion(out_dir: Path, reduced: bool) -> dict:
    from workers.experiments.fusion import run

    return run(out_dir, reduced)


EXPERIMENTS: dict[str, Callable[[Path, bool], dict]] = {
    "realism": _realism,
    "fig4b": _fig4b,
    "table1": _table1,
    "table2": _table2,
    "fig6": _detection("fig6"),
    "fig10": _detection("fig10"),
    "fig13": _detection("fig13"),
    "table6": _reclassify("table6"),
    "fig14": _reclassify("fig14"),
    "fig15": _reclassify("fig15"),
    "fig16": _reclassify("fig16"),
    "foreground": _foreground,
    "segmentation": _segmentation,
    "fusion": _fusion,
}
