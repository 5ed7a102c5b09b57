"""Fig. 13 of [SEED000] as a text table, slsim's scores beside the paper's."""

from __future__ import annotations

import math

from slsim.scoring.confusion import PAPER_FIG13, PAPER_TARGET_M, Confusion

ROWS = (("Total Images (#)", "total", "{:d}"), ("# Obstacles", "obstacles", "{:d}"),
        ("# Clear Path", "clear", "{:d}"), ("True Pos", "tp", "{:d}"), ("True Neg", "tn", "{:d}"),
        ("False Pos", "fp", "{:d}"), ("False Neg", "fn", "{:d}"),
        ("Obstacle Acc (%)", "obstacle_accuracy", "pct"), ("False Alarm Rate (%)", "false_alarm_rate", "pct"),
        ("F1 Score", "f1", "{:.2f}"))


def _cell(value, fmt: str) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "-"
    if fmt == "pct":
        return f"{100 * value:.1f}"
    return fmt.format(value)


def fig13_table(scores: dict, paper: bool = False) -> str:
    """Rows of Fig. 13 for each condition of ``scores`` (name ->
    :class:`~slsim.scoring.harness.ConditionScore`), then the same rows
    without transition frames; with ``paper``, the paper's column beside
    each condition it reports."""
    columns: list[tuple[str, Confusion, Confusion | None]] = []
    for name, s in scores.items():
        columns.append((name, s.confusion(), s.confusion(False)))
        if paper and name in PAPER_FIG13:
            columns.append((f"paper {PAPER_TARGET_M[name]:g} m", PAPER_FIG13[name], None))
    width = max([22] + [len(c[0]) + 2 for c in columns])
    head = f"{'':<22}" + "".join(f"{c[0]:>{width}}" for c in columns)
    lines = [head]
    for label, key, fmt in ROWS:
        lines.append(f"{label:<22}" + "".join(f"{_cell(getattr(c[1], key), fmt):>{width}}" for c in columns))
    lines.append("without transition frames:")
    for label, key, fmt in ROWS[:1] + ROWS[7:]:
        lines.append(f"{label:<22}" + "".join(
            f"{(_cell(getattr(c[2], key), fmt) if c[2] is not None else '-'):>{width}}" for c in columns))
    return "\n".join(lines)
