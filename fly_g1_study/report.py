"""The study report: one self-contained HTML page (figures embedded as base64 PNG) and a Markdown twin.

Contents: the terrain-speed table in the paper's format next to the paper's rows, the headline macros next to
the paper's values, every figure (or the reason it was skipped), the float64-vs-ONNX numerical check and the
component counts of the checkpoint, the logged z summary, and a provenance block (commit, checkpoint hashes,
machine, wall times).
"""

from __future__ import annotations

import base64
import datetime as dt
import html
import os
import platform
from pathlib import Path
from typing import Any

from fly_g1_sim.config import repo_root
from fly_g1_study.analysis import StudyData, condition_table
from fly_g1_study.summary import paper_values

FIGURE_TITLES = {
    "outcomes": "All planned condition outcomes",
    "interventions": "What changes the deployed controller? Substitutions and state reset",
    "traces": "Forward position traces",
    "trajectories": "Termination and trajectory-deviation cases",
    "connectivity": "Connectivity of W",
    "core_size": "Soma projection and component counts",
    "core_activity": "Recorded core activity",
    "atlas": "Terrain atlas",
    "rough_sequence": "Rough-ground sequence",
    "reset_frames": "Matched-time state reset",
    "slope_stair": "Slope and stair sequences",
}


def checkpoint_facts(path: str | Path | None) -> dict[str, Any]:
    """Component counts and the numerical check of the t_graph checkpoint (``error`` key if unavailable)."""
    from fly_g1_policy.checkpoint import component_counts, load_checkpoint, numerical_check
    from fly_g1_policy.controllers import default_checkpoint, resolve_checkpoint
    from fly_g1_sim.typed_config import load

    try:
        p = resolve_checkpoint(str(path)) if path else default_checkpoint()
        ckpt = load_checkpoint(p)
        check = numerical_check(ckpt)
    except Exception as exc:  # a missing or foreign checkpoint is reported, not fatal
        return {"path": str(path), "error": f"{type(exc).__name__}: {exc}"}
    tol = float(load("core").numerical_check.tolerance)
    worst = max(v for k, v in check.items() if k.startswith("max_err"))
    return {
        "path": str(p),
        "sha256": ckpt.sha256,
        "counts": component_counts(ckpt),
        "check": check,
        "tolerance": tol,
        "check_passed": bool(worst <= tol),
    }


def _shown_path(path: Path) -> str:
    """``path`` relative to the checkout when inside it, else its last component: a report names no
    absolute path of the machine it was made on."""
    try:
        return str(path.resolve().relative_to(repo_root()))
    except ValueError:
        return path.name


def provenance(data: StudyData) -> dict[str, Any]:
    """Commit, checkpoints, creation time of the protocol, machine and wall times."""
    walls: dict[str, float] = {}
    for r in data.rows:
        if r.get("wall_s") is not None:
            key = f"{r['controller']}/{r['intervention']}"
            walls[key] = walls.get(key, 0.0) + float(r["wall_s"])
    proto = data.protocol
    return {
        "source": f"{data.source}: {_shown_path(Path(data.root))}",
        "commit": proto.get("commit", "unknown"),
        "created": proto.get("created", "unknown"),
        "checkpoints": proto.get("checkpoints", {}),
        "backends": sorted({str(r.get("backend", "?")) for r in data.rows}),
        "machine": f"{platform.node()} | {platform.platform()} | {os.cpu_count()} CPUs | "
        f"Python {platform.python_version()}",
        "wall_s": {k: round(v, 1) for k, v in sorted(walls.items())},
        "report_created": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
    }


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return f"{v:,}"
    if isinstance(v, float):
        return "–" if v != v else f"{v:.{digits}f}"
    return str(v)


def _tables(data: StudyData, summary: dict[str, Any]) -> dict[str, tuple[list[str], list[list[str]]]]:
    """Header + rows of each report table (shared by HTML and Markdown)."""
    from fly_g1_study.figures import _display

    paper = paper_values()
    prow = {(c[0], float(c[1])): c for c in paper.conditions}
    cond = []
    for r in condition_table(data):
        p = prow.get((r["terrain"], r["speed"]))
        cond.append(
            [
                _display(r["terrain"]),
                f"{r['speed']:.1f}",
                f"{r['t_graph_success']}/{r['t_graph_n']}",
                _fmt(r["median_dx"], 2),
                _fmt(r["median_ev"], 3),
                f"{r['reference_success']}/{r['reference_n']}",
                f"{p[2]}/3 | {p[3]:.2f} | {p[4]:.3f} | {p[5]}/3" if p else "–",
            ]
        )
    den = summary["denominators"]
    macros = []
    for item in summary["paper_comparison"]:
        value = _fmt(item["value"])
        if item["name"] in den:
            value += f" / {den[item['name']]}"
        macros.append([item["name"], value, _fmt(item["paper"])])
    z = summary["z"]
    ztab = [[k, _fmt(v, 6) if isinstance(v, float) else _fmt(v)] for k, v in z.items()]
    return {
        "conditions": (
            [
                "Terrain",
                "v (m/s)",
                "T_graph",
                "Δx (m)",
                "E_v (m/s)",
                "reference",
                "paper: T_graph | Δx | E_v | R1",
            ],
            cond,
        ),
        "macros": (["Macro", "This study", "Paper"], macros),
        "z": (["Logged z (intact t_graph calls)", "Value"], ztab),
    }


def _check_tables(facts: dict[str, Any]) -> dict[str, tuple[list[str], list[list[str]]]]:
    if "error" in facts:
        return {"checkpoint": (["Checkpoint", "Problem"], [[facts["path"], facts["error"]]])}
    from fly_g1_policy.checkpoint import format_component_counts

    counts = [line.strip().rsplit(None, 1) for line in format_component_counts(facts["counts"]).splitlines()]
    check = [[k, f"{v:.3g}" if k.startswith("max_err") else _fmt(int(v))] for k, v in facts["check"].items()]
    check.append(
        ["tolerance", f"{facts['tolerance']:.1g} ({'passed' if facts['check_passed'] else 'FAILED'})"]
    )
    return {
        "counts": (["Component", "Count"], counts),
        "check": (["float64 vs ONNX Runtime", "max |error|"], check),
    }


def _html_table(header: list[str], rows: list[list[str]], cls: str) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(h.replace("|", "\\|") for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |" for row in rows]
    return "\n".join(lines)


STYLE = """body{font-family:sans-serif;max-width:1200px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}
th{background:#eee}td:first-child{text-align:left}figure{margin:1.5em 0}img{max-width:100%}
.note{color:#a33}pre{background:#f5f5f5;padding:8px}"""


def write_report(
    data: StudyData,
    summary: dict[str, Any],
    figures: dict[str, Path | str],
    facts: dict[str, Any],
    out_dir: Path,
) -> tuple[Path, Path]:
    """Write ``report.html`` (self-contained) and ``report.md`` (figures linked) under ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    tables = {**_tables(data, summary), **_check_tables(facts)}
    prov = provenance(data)
    paper_src = paper_values().source
    h = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>fly_g1 study report</title>"
        f"<style>{STYLE}</style>"
        "</head><body><h1>fly_g1 study report</h1>",
        f"<p>{len(data.rows)} runs, {len(data.probes)} probe states; source {html.escape(prov['source'])}. "
        f"Paper values: {html.escape(paper_src)}.</p>",
    ]
    md = [
        "# fly_g1 study report",
        "",
        f"{len(data.rows)} runs, {len(data.probes)} probe states; source "
        f"{prov['source']}. Paper values: {paper_src}.",
        "",
    ]
    sections = [
        ("Terrain-speed summary", "conditions"),
        ("Headline counts", "macros"),
        ("Logged descending output z", "z"),
    ]
    for title, key in sections:
        h += [f"<h2>{title}</h2>", _html_table(*tables[key], key)]
        md += [f"## {title}", "", _md_table(*tables[key]), ""]
    h.append("<h2>Figures</h2>")
    md += ["## Figures", ""]
    for name, item in figures.items():
        title = FIGURE_TITLES.get(name, name)
        if isinstance(item, Path) and item.is_file():
            b64 = base64.b64encode(item.read_bytes()).decode("ascii")
            h.append(
                f'<figure id="fig-{name}"><img alt="{html.escape(title)}" src="data:image/png;base64,{b64}">'
                f"<figcaption>{html.escape(title)}</figcaption></figure>"
            )
            rel = os.path.relpath(item, out_dir)
            md += [f"![{title}]({rel})", ""]
        else:
            h.append(f'<p class="note">{html.escape(title)}: {html.escape(str(item))}</p>')
            md += [f"*{title}: {item}*", ""]
    h.append("<h2>Checkpoint</h2>")
    md += ["## Checkpoint", ""]
    h.append(
        f"<p>{html.escape(str(facts.get('path')))} sha256 {html.escape(str(facts.get('sha256', '–')))}</p>"
    )
    md += [f"{facts.get('path')} sha256 {facts.get('sha256', '–')}", ""]
    for key in ("counts", "check", "checkpoint"):
        if key in tables:
            h.append(_html_table(*tables[key], key))
            md += [_md_table(*tables[key]), ""]
    prov_rows = [[k, str(v)] for k, v in prov.items()]
    h += ["<h2>Provenance</h2>", _html_table(["Item", "Value"], prov_rows, "provenance"), "</body></html>"]
    md += ["## Provenance", "", _md_table(["Item", "Value"], prov_rows), ""]
    html_path, md_path = out_dir / "report.html", out_dir / "report.md"
    html_path.write_text("\n".join(h), encoding="utf-8")
    md_path.write_text("\n".join(md), encoding="utf-8")
    return html_path, md_path
