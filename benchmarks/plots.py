"""``python -m benchmarks.plots``: plots of the committed results, where a plot says more than a table.

The numbers are read back from the tables that ``python -m benchmarks.inbetween`` (``docs/evaluation.md``) and
``python -m benchmarks cleanup`` (``docs/benchmarks.md``) wrote, so a plot always shows the committed
numbers and needs no second run:

* ``docs/images/plots/lafan1.png``: LaFAN1's protocol, L2P and foot skate of the new frames against the
  transition length, per data set, for ``interp``, segue's methods, the default and ``match`` with its support
  feet (with the ground truth's own skate); placed in ``docs/evaluation.md`` as the section "Plots" (between ``<!-- plots -->`` markers,
  which ``benchmarks.inbetween`` keeps when it rewrites the rest).
* ``docs/images/plots/cleanup.png``: the largest foot skate per frame during contacts on every shared clip,
  before and after ``segue cleanup`` (log scale); shown in ``docs/contacts.md``.
"""

from __future__ import annotations

import re
import sys

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from benchmarks import REPO
from benchmarks.gallery import save_png
from benchmarks.inbetween import put_section

EVALUATION = REPO / "docs" / "evaluation.md"
BENCHMARKS = REPO / "docs" / "benchmarks.md"
FOLDER = REPO / "docs" / "images" / "plots"
LENGTHS = (5, 15, 30, 45)
#: the in-betweening default and the transitions' default (with their support feet), as the evaluation names them.
DEFAULT_ROW = "match + support"
TRANSITION_ROW = "inertialize + support"
#: rows drawn, with their style: the baseline and the default stand out, the other methods stay light.
STYLES = {
    "interp": {"color": "#d62728", "linewidth": 2.0, "marker": "o"},
    "hermite": {"color": "#9e9e9e", "linewidth": 1.0, "linestyle": "--"},
    "crossfade": {"color": "#bdbdbd", "linewidth": 1.0, "linestyle": ":"},
    "inertialize": {"color": "#6baed6", "linewidth": 1.2},
    TRANSITION_ROW: {"color": "#08519c", "linewidth": 1.8, "marker": "s"},
    DEFAULT_ROW: {"color": "#756bb1", "linewidth": 2.4, "marker": "o"},
    "truth": {"color": "#2ca02c", "linewidth": 1.5, "linestyle": "-."},
}
MARKER = "plots"


def table_rows(text: str) -> dict[str, list[str]]:
    """``{row name: cells}`` of the Markdown table that starts ``text`` (bold and "(default)" / "(transitions' default)" removed)."""
    rows = {}
    for line in text.splitlines():
        if not line.startswith("| ") or line.startswith("|---") or line.startswith("| row") or line.startswith("| :"):
            if rows:
                break
            continue
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        name = re.sub(r"\*\*|\s*\((transitions' )?default\)", "", cells[0]).strip()
        rows[name] = cells[1:]
    return rows


def lafan_tables(text: str) -> dict[str, dict[str, dict[str, list[float]]]]:
    """Per data set of the first part of ``docs/evaluation.md`` (only the target frame seen): per row, the
    L2P and skate values at the four lengths (NaN where a cell is empty)."""
    first_part = text.split("## With the 10 frames after the target visible")[0]
    found = {}
    for match in re.finditer(r"^## ([^\n]+?) \(\d+ clips?, \d+ windows\)\n\n(.*?)(?=^## |\Z)", first_part,
                             flags=re.MULTILINE | re.DOTALL):
        header = next(line for line in match.group(2).splitlines() if line.startswith("| row"))
        columns = [cell.strip() for cell in header.strip().strip("|").split("|")][1:]
        rows = {}
        for name, cells in table_rows(match.group(2)).items():
            values = dict(zip(columns, cells))
            rows[name] = {metric: [float(values[f"{metric} {n}"] or "nan") for n in LENGTHS] for metric in ("L2P", "skate")}
        found[match.group(1)] = rows
    if not found:
        raise ValueError(f"{EVALUATION}: no LaFAN1 tables found (run python -m benchmarks.inbetween)")
    return found


def cleanup_table(text: str) -> list[tuple[str, float, float]]:
    """``(clip, largest skate before, after)`` in cm per frame from the cleanup section of benchmarks.md."""
    match = re.search(r"<!-- benchmark: cleanup -->\n(.*?)<!-- end benchmark: cleanup -->", text, flags=re.DOTALL)
    if not match:
        raise ValueError(f"{BENCHMARKS}: no cleanup section (run python -m benchmarks cleanup)")
    body = match.group(1)
    header = next(line for line in body.splitlines() if line.startswith("| clip"))
    columns = [cell.strip() for cell in header.strip().strip("|").split("|")]
    column = next(i for i, name in enumerate(columns) if name.startswith("skate max"))
    found = []
    for line in body.splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if line.startswith("| ") and len(cells) == len(columns) and cells[0] != "clip" and not cells[0].startswith("-"):
            before, after = (float(v) for v in cells[column].split("→"))
            found.append((cells[0], before, after))
    return found


def _image(figure: Figure) -> np.ndarray:
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def lafan_figure(tables: dict) -> np.ndarray:
    """L2P (top) and foot skate of the new frames (bottom) against the length, one column per data set."""
    figure = Figure(figsize=(12, 5.6), dpi=100)
    axes = figure.subplots(2, len(tables), squeeze=False)
    for column, (name, rows) in enumerate(tables.items()):
        for row, metric in enumerate(("L2P", "skate")):
            ax = axes[row, column]
            for label, style in STYLES.items():
                if label in rows and not np.all(np.isnan(rows[label][metric])):
                    ax.plot(LENGTHS, rows[label][metric], label=label, **style)
            ax.set_xticks(LENGTHS)
            ax.grid(alpha=0.3)
            if row == 0:
                ax.set_title(name, fontsize=11)
            else:
                ax.set_xlabel("transition length (frames at 30 fps)")
        axes[0, 0].set_ylabel("L2P (lower is better)")
        axes[1, 0].set_ylabel("foot skate of the new frames, cm/s")
    handles, labels = axes[1, 0].get_legend_handles_labels()
    labels = [f"{label} (default)" if label == DEFAULT_ROW else f"{label} (transitions' default)"
              if label == TRANSITION_ROW else label for label in labels]
    figure.legend(handles, labels, loc="lower center", ncol=len(labels), frameon=False, fontsize=9)
    figure.tight_layout(rect=(0, 0.06, 1, 1))
    return _image(figure)


def cleanup_figure(rows: list[tuple[str, float, float]]) -> np.ndarray:
    """Largest skate per frame during contacts before and after cleanup, one bar pair per clip (log scale)."""
    figure = Figure(figsize=(9, 0.28 * len(rows) + 1.4), dpi=100)
    ax = figure.subplots()
    positions = np.arange(len(rows))[::-1]
    floor = 1e-14  # a bar needs a positive length on a log scale; clips without contacts show no bar
    before = np.array([max(r[1], floor) for r in rows])
    after = np.array([max(r[2], floor) for r in rows])
    ax.barh(positions + 0.2, before, height=0.4, color="#d62728", label="before")
    ax.barh(positions - 0.2, after, height=0.4, color="#08519c", label="after segue cleanup")
    ax.set_xscale("log")
    ax.set_xlim(floor, 10)
    ax.set_yticks(positions, [r[0] for r in rows], fontsize=8)
    ax.set_xlabel("largest foot skate during contacts, cm per frame (1.7 m person)")
    ax.grid(axis="x", alpha=0.3)
    ax.legend(loc="lower right", fontsize=9)
    figure.tight_layout()
    return _image(figure)


def evaluation_section() -> str:
    return (
        "## Plots\n\n"
        "L2P and foot skate of the new frames against the transition length (the first tables above: only the "
        "target frame seen), written by `python -m benchmarks.plots` from those tables:\n\n"
        "![LaFAN1 protocol: L2P and foot skate against the length](images/plots/lafan1.png)\n"
    )


def main(argv: list[str] | None = None) -> int:
    FOLDER.mkdir(parents=True, exist_ok=True)
    size = save_png(lafan_figure(lafan_tables(EVALUATION.read_text(encoding="utf-8"))), FOLDER / "lafan1.png")
    print(f"wrote {FOLDER / 'lafan1.png'} ({size / 1024:.0f} KB)", file=sys.stderr)
    put_section(EVALUATION, MARKER, evaluation_section())
    print(f"wrote the section Plots of {EVALUATION}", file=sys.stderr)
    size = save_png(cleanup_figure(cleanup_table(BENCHMARKS.read_text(encoding="utf-8"))), FOLDER / "cleanup.png")
    print(f"wrote {FOLDER / 'cleanup.png'} ({size / 1024:.0f} KB)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
