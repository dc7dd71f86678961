"""The leaderboard's designs figure stays readable with many methods (issue 49 item 9): its
panels wrap into rows of :data:`~c2bench.leaderboard.plots.DESIGN_COLUMNS` instead of one
row that the results page shrinks to a strip, and the heatmaps share one colour scale."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.image import imread
from test_report import HC, QUAD, run_dir_for, write_experiment, write_run

from c2bench.leaderboard.aggregate import build_report
from c2bench.leaderboard.plots import _PANEL_SIZE, DESIGN_COLUMNS, plot_design_choices

METHODS = ["c2", "random", "coadapt_tb", "coadapt_sp", "c2_single"]
DPI = 120  # plots._save's


def _table(root: Path, env_id: str, methods: list[str]):
    root.mkdir(exist_ok=True)
    write_experiment(
        root,
        {"name": "many", "profile": "smoke", "envs": [env_id], "methods": methods, "seeds": [0]},
    )
    for method in methods:
        write_run(run_dir_for(root, "", env_id, method, 0), env_id, method, 0, [1.0, 2.0, 3.0])
    (table,) = build_report(root).tables
    assert list(table.methods) == methods
    return table


def test_many_methods_wrap_into_rows_of_readable_panels(tmp_path: Path) -> None:
    table = _table(tmp_path / "hc", HC, METHODS)
    height, width, _ = imread(plot_design_choices(table, tmp_path / "hc.png")).shape
    rows = -(-len(METHODS) // DESIGN_COLUMNS)
    # One row of five 4.2-inch panels was 2520 px wide and 456 px high.
    assert width == round(DESIGN_COLUMNS * _PANEL_SIZE[0] * DPI)
    assert height >= rows * _PANEL_SIZE[1] * DPI
    # The quadruped's front/rear scatter wraps the same way.
    table = _table(tmp_path / "quad", QUAD, METHODS[:3])
    height, width, _ = imread(plot_design_choices(table, tmp_path / "quad.png")).shape
    assert width == round(DESIGN_COLUMNS * _PANEL_SIZE[0] * DPI) and height > width / 2


def test_one_method_is_one_panel(tmp_path: Path) -> None:
    table = _table(tmp_path, HC, ["c2"])
    image = imread(plot_design_choices(table, tmp_path / "one.png"))
    assert image.shape[1] == round(_PANEL_SIZE[0] * DPI)
    assert np.ptp(image[..., :3]) > 0  # something is drawn
