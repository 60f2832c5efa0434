"""`fly-g1 analyze` and `fly-g1 report`: load -> summary -> tables -> figures (-> report)."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fly_g1_study.analysis import StudyData, load, uncounted_warnings, write_tables
from fly_g1_study.summary import build_summary


@dataclass
class Analysis:
    data: StudyData
    summary: dict[str, Any]
    tables: list[Path]
    figures: dict[str, Path | str]


def default_out(paths: list[Path], leaf: str) -> Path:
    """``<study>/<leaf>`` for a study directory, ``./<leaf>`` for bags."""
    if len(paths) == 1 and (paths[0] / "results.jsonl").is_file():
        return paths[0] / leaf
    return Path(leaf)


def study_checkpoint(data: StudyData) -> str | None:
    """Path of the study's t_graph checkpoint from protocol.json, if recorded."""
    ck = data.protocol.get("checkpoints", {}) or {}
    item = ck.get("t_graph")
    return item.get("path") if isinstance(item, dict) else None


def analyze(
    paths: list[Path],
    out_dir: Path,
    images: bool = True,
    connectome: Any = None,
    counts: dict[str, int] | None = None,
    data: StudyData | None = None,
) -> Analysis:
    """Load ``paths`` (unless ``data`` is given), write CSV/JSON tables and every figure under ``out_dir``."""
    from fly_g1_study.figures import all_figures

    data = data if data is not None else load(paths)
    for line in uncounted_warnings(data):
        print(f"warning: {line}", file=sys.stderr)
    summary = build_summary(data)
    tables = write_tables(data, out_dir, summary)
    if connectome is None:
        from fly_g1_policy.connectome import build_connectome

        connectome = build_connectome()
    figures = all_figures(data, out_dir / "figures", connectome, counts, images=images)
    return Analysis(data, summary, tables, figures)


def report(paths: list[Path], out_dir: Path, images: bool = True) -> tuple[Analysis, Path, Path]:
    """Analysis plus report.html / report.md under ``out_dir``."""
    from fly_g1_study.report import checkpoint_facts, write_report

    data = load(paths)
    facts = checkpoint_facts(study_checkpoint(data))
    result = analyze(paths, out_dir, images, counts=facts.get("counts"), data=data)
    html_path, md_path = write_report(result.data, result.summary, result.figures, facts, out_dir)
    return result, html_path, md_path
