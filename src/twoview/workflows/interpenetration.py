"""``twoview interpenetration RUN_DIR ...``: the mixing of two labelled sets against time, and Fig. 8.

Given the conventional and the Monaghan's-trick runs of spam-free-expansion,
the figure is the Fig. 8 analogue: the final positions coloured by label for
each run, and I(t) (twoview.analysis.mixing) for all of them.
"""

from __future__ import annotations

from pathlib import Path

from ..analysis.mixing import interpenetration_series
from ..errors import InputError
from ..plotting import fig8_figure
from ..rundir import read_summary, staged, write_json
from .analysis import run_h


def _label(run_dir: Path) -> str:
    s = read_summary(run_dir)
    xsph = s["parameters"].get("xsph")
    return f"{run_dir.name}: " + (f"Monaghan's trick {xsph:g}" if xsph else "conventional") + f" ({s['engine']})"


def interpenetration_workflow(run_dirs, out_dir, h: float | None = None) -> dict:
    runs = [Path(d) for d in run_dirs]
    if not runs:
        raise InputError("give at least one run directory")
    series = {_label(d): interpenetration_series(d, run_h(d, h)) for d in runs}
    with staged(out_dir) as stage:
        record = {"measure": "mass-weighted mixing entropy of the two labels on cells about h wide, / ln 2 "
                             "(0 unmixed, 1 fully mixed)",
                  "runs": {k: {"time": v["time"].tolist(), "interpenetration": v["interpenetration"].tolist(),
                               "final": float(v["interpenetration"][-1])} for k, v in series.items()}}
        write_json(stage / "interpenetration.json", record)
        fig8_figure(stage / "fig8.png", series)
    return record
