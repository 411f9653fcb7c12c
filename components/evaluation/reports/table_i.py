"""The paper's Table I beside ours: Markdown, CSV and a figure, for a run's artefacts.

Rows are the planners of one results document (Random, Zigzag, the trained policy, ...),
each under its name in the document (the console's: ``policy`` is the trained policy);
columns are ours (coverage, distance, rotations) and, on the paper's room (``living20``),
the paper's distance and rotations (Random / Zigzag / ALL(PPO)); then ours again: the
cleaning time in seconds, the paper's return (the env's unshaped reward summed) and the
collisions, which the paper's table does not give. The Markdown (``table_i.md``, and a
training run's description) rounds every number for reading; the CSV keeps them.
"""

from __future__ import annotations

import csv
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from components.evaluation.reports.report import PAPER_MAP, PAPER_TABLE_I

COLUMNS = ("planner", "paper_label", "coverage", "cleaned_all", "distance_m", "rotations",
           "paper_distance_m", "paper_rotations", "cleaning_time_s", "paper_return", "collisions")
#: The Markdown table's columns: (column, heading), in reading order.
MARKDOWN = (("planner", "planner"), ("paper_label", "paper's row"), ("cleaned_all", "cleaned"),
            ("coverage", "coverage"), ("distance_m", "distance m"), ("rotations", "rotations"),
            ("collisions", "collisions"), ("cleaning_time_s", "time s"), ("paper_return", "return"),
            ("paper_distance_m", "paper distance m"), ("paper_rotations", "paper rotations"))


def _rounded(value: Any) -> Any:
    """``value`` to 0.1, or empty for a document written before the field existed."""
    return "" if value is None else round(float(value), 1)


def table_rows(doc: Mapping[str, Any], policy_label: str = "policy") -> list[dict[str, Any]]:
    """One row per planner; the paper's columns only on its room (else empty)."""
    paper = doc["map"] == PAPER_MAP
    rows = []
    for p in doc["planners"]:
        ref = PAPER_TABLE_I.get(p["planner"]) if paper else None
        rows.append({"planner": policy_label if p["planner"] == "policy" else p["planner"],
                     "paper_label": ref[0] if ref else "", "coverage": round(float(p["coverage"]), 4),
                     "cleaned_all": round(float(p["cleaned_all"]), 4), "distance_m": round(float(p["distance_m"]), 1),
                     "rotations": round(float(p["rotations"]), 1),
                     "paper_distance_m": ref[1] if ref else "", "paper_rotations": ref[2] if ref else "",
                     "cleaning_time_s": _rounded(p.get("cleaning_time_s")),
                     "paper_return": _rounded(p.get("paper_return")), "collisions": _rounded(p.get("collisions"))})
    return rows


def _cell(column: str, value: Any) -> str:
    """A Markdown cell: shares as percentages, numbers to 0.1 with thousands separators."""
    if value == "" or value is None:
        return ""
    if column in ("coverage", "cleaned_all"):
        return f"{100 * float(value):.1f}%" if column == "coverage" else f"{100 * float(value):.0f}%"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{value:,}" if isinstance(value, int) else f"{value:,.1f}"
    return str(value)


def table_markdown(doc: Mapping[str, Any], policy_label: str = "policy", level: int = 1) -> str:
    """Table I as a Markdown table, under a heading of ``level`` naming the room."""
    rows = table_rows(doc, policy_label)
    head = "| " + " | ".join(h for _, h in MARKDOWN) + " |"
    rule = "|" + "|".join("---" for _ in MARKDOWN) + "|"
    body = ["| " + " | ".join(_cell(c, r[c]) for c, _ in MARKDOWN) + " |" for r in rows]
    note = ("The paper's columns are its Table I (its own 20x20 room); ours is the built-in living20."
            if doc["map"] == PAPER_MAP else f"The paper measured another room ({PAPER_MAP}): no paper columns here.")
    if "speed_mps" in doc:
        note += (f" time s: the cleaning time, distance / {doc['speed_mps']:g} m/s + rotations x {doc['turn_s']:g} s "
                 "per 45 degrees; return: the env's unshaped reward summed over the episode (0 is perfect); collisions: "
                 "steps into an obstacle or the wall.")
    title = f"Table I on {doc['map']} ({doc['height']}x{doc['width']}, lower bound {doc['lower_bound_m']:.1f} m)"
    return "\n".join([f"{'#' * level} {title}", "", head, rule, *body, "", note]) + "\n"


def draw_figure(rows: list[dict[str, Any]], title: str) -> Any:
    """Distance and rotations per planner as horizontal bars (a matplotlib figure): each planner's name
    has a line of its own, so long names (``boustrophedon``) never run into their neighbours."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 1.4 + 0.55 * len(rows)), sharey=True)
    labels = [r["planner"] for r in rows]
    y = list(range(len(rows)))
    for ax, ours, paper, unit in ((axes[0], "distance_m", "paper_distance_m", "distance (m)"),
                                  (axes[1], "rotations", "paper_rotations", "rotations")):
        bars = ax.barh([i - 0.2 for i in y], [r[ours] for r in rows], 0.4, label="ours", color="#2e6bd1")
        ax.bar_label(bars, fmt="%.0f", fontsize=7, padding=2)
        ref = [r[paper] if r[paper] != "" else 0 for r in rows]
        if any(ref):
            ax.barh([i + 0.2 for i in y], ref, 0.4, label="paper", color="#f2c200")
        ax.set_xscale("log")  # Random is two orders of magnitude above the rest
        ax.set_xlabel(unit + " (log)")
        ax.grid(axis="x", alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    axes[0].set_yticks(y, labels)
    axes[0].invert_yaxis()  # the table's order, top to bottom
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def _figure(rows: list[dict[str, Any]], title: str, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig = draw_figure(rows, title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_table_i(doc: Mapping[str, Any], out_dir: str | Path, policy_label: str = "policy") -> list[Path]:
    """``table_i.md``, ``table_i.csv`` and ``table_i.png`` in ``out_dir``; returns the files."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = table_rows(doc, policy_label)
    md = out / "table_i.md"
    md.write_text(table_markdown(doc, policy_label), encoding="utf-8")
    csv_path = out / "table_i.csv"
    with csv_path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(COLUMNS))
        writer.writeheader()
        writer.writerows(rows)
    png = _figure(rows, f"Table I on {doc['map']}: ours vs the paper", out / "table_i.png")
    return [md, csv_path, png]
