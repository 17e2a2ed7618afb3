"""What ``pmke compare --out DIR`` adds beside its table: figures, replays and an index page.

Layout under ``DIR`` (the result folders ``DIR/CONFIG/PLANNER`` already exist)::

    index.html                   the table as HTML, links to everything below
    CONFIG/figures/NAME.png|svg  the plots comparing the planners (see pmke_viz.plots)
    CONFIG/replay.html           the 3D replay, planners side by side (reference first)

The compare replays keep every k-th IK step as a keyframe, the largest k that still
gives 25 keyframes per second (k = 4 for dt = 0.01 s), so that a compare of many
configs stays quick to write and to load; ``pmke replay`` keeps every step by default.
"""

from __future__ import annotations

import html
from pathlib import Path

import pmke
from pmke.studies.compare import format_table
from pmke_viz.files import staged
from pmke_viz.plots import make_figures, save_figures
from pmke_viz.replay import build_replay, stride_for_rate
from pmke_viz.runs import Run, runs_from_results

COMPARE_KEYFRAME_RATE = 25.0  # keyframes per second in the compare replays (see the module docstring)
_CSS = """body{font:15px/1.4 sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0}th,td{border:1px solid #bbb;padding:4px 10px;text-align:right}
th:first-child,td:first-child{text-align:left}th{background:#eee}
.figs{display:flex;flex-wrap:wrap;gap:10px}.figs img{width:340px;border:1px solid #ddd}"""


def write_compare_artifacts(out: Path, table: dict, results: dict[str, dict[str, pmke.Result]]) -> list[str]:
    """Write per-config figures and replay pages, and ``index.html``, into ``out``; return the problems.

    Everything is produced in a temporary folder first and moved in at the end. A replay
    that cannot be built (a mesh file missing, say) is reported in its section of the
    index and in the list returned, and costs nothing else.
    """
    out = Path(out)
    ref = table.get("reference")
    sections, problems = [], []
    with staged(out) as tmp:
        for cfg, per in results.items():
            order = ([ref] if ref in per else []) + [p for p in per if p != ref]  # the paper puts PMKE left
            runs = runs_from_results({p: per[p] for p in order}, {p: out / cfg / p for p in order})
            figures = tmp / cfg / "figures"
            figures.mkdir(parents=True)
            names = list(dict.fromkeys(p.stem for p in save_figures(make_figures(runs), figures)))
            stride = min(stride_for_rate(r.dt, COMPARE_KEYFRAME_RATE) for r in runs)
            try:
                build_replay(runs, stride=stride).write_html(tmp / cfg / "replay.html")
                missing = None
            except (pmke.PmkeError, OSError, ValueError) as exc:
                missing = f"{cfg}: replay not written: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
                problems.append(missing)
            sections.append(_section(cfg, runs, names, missing))
        (tmp / "index.html").write_text(_index(table, sections), encoding="utf-8")
    return problems


def markdown_table_html(markdown: str) -> str:
    """A Markdown pipe table (as :func:`pmke.studies.compare.format_table` writes it) as an HTML table."""
    rows = [line.strip().strip("|").split("|") for line in markdown.splitlines() if line.strip().startswith("|")]
    if not rows:
        return ""
    head, body = rows[0], [r for r in rows[1:] if not set("".join(r)) <= set("-: ")]
    cells = ["<tr>" + "".join(f"<th>{html.escape(c.strip())}</th>" for c in head) + "</tr>"]
    cells += ["<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in r) + "</tr>" for r in body]
    return "<table>\n" + "\n".join(cells) + "\n</table>"


def _section(cfg: str, runs: list[Run], figures: list[str], missing: str | None = None) -> str:
    c = html.escape(cfg)
    replay = (f'<strong>{html.escape(missing)}</strong>' if missing else f'<a href="{c}/replay.html">3D replay</a> '
              f"(planners side by side, left to right: {', '.join(html.escape(r.label) for r in runs)})")
    folders = ", ".join(f'<a href="{c}/{html.escape(r.label)}/result.json">{html.escape(r.label)}</a>' for r in runs)
    imgs = "".join(f'<a href="{c}/figures/{n}.svg"><img src="{c}/figures/{n}.png" alt="{c} {n}"></a>'
                   for n in figures)
    return f'<h2 id="{c}">{c}</h2>\n<p>{replay} &middot; results: {folders}</p>\n<div class="figs">{imgs}</div>'


def _index(table: dict, sections: list[str]) -> str:
    return (
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>pmke compare</title>"
        f"<style>{_CSS}</style></head><body>\n<h1>pmke compare</h1>\n"
        f"<p>Integral of {html.escape(table.get('cost', 'kinetic_energy').replace('_', ' '))} per planner "
        "(paper Table 5 layout): "
        '<a href="compare.md">compare.md</a>, <a href="compare.json">compare.json</a></p>\n'
        + markdown_table_html(format_table(table, markdown=True))
        + "\n" + "\n".join(sections) + "\n</body></html>\n"
    )
