"""Table I's picture: every planner's label readable, none over another."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from components.evaluation.reports.table_i import draw_figure, table_rows, write_table_i  # noqa: E402

PLANNERS = [("policy", 0.97, 260.0, 180.0), ("random", 0.8, 19699.57, 12000.0), ("zigzag", 1.0, 230.0, 120.0),
            ("boustrophedon", 1.0, 215.0, 110.0), ("cleaner", 1.0, 205.0, 130.0)]
DOC = {"map": "living20", "height": 20, "width": 20, "lower_bound_m": 199.5,
       "planners": [{"planner": p, "coverage": c, "cleaned_all": 1.0, "distance_m": d, "rotations": r}
                    for p, c, d, r in PLANNERS]}


def test_table_i__the_planner_labels_of_the_main_jobs_five_planners_do_not_overlap(tmp_path):
    fig = draw_figure(table_rows(DOC, "ppo-all"), "Table I")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    labels = [t for t in fig.axes[0].get_yticklabels() if t.get_text()]
    assert [t.get_text() for t in labels] == ["ppo-all", "random", "zigzag", "boustrophedon", "cleaner"]
    boxes = [t.get_window_extent(renderer) for t in labels]
    assert not [(a, b) for i, a in enumerate(boxes) for b in boxes[i + 1:] if a.overlaps(b)]
    assert all(b.x0 >= 0 for b in boxes)  # inside the picture
    plt.close(fig)
    files = write_table_i(DOC, tmp_path, "ppo-all")
    assert [f.name for f in files] == ["table_i.md", "table_i.csv", "table_i.png"] and files[2].stat().st_size > 0
