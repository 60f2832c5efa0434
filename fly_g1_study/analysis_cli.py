"""`fly-g1 analyze`, `fly-g1 report`, `fly-g1 render`: subcommands added to the fly-g1 parser.

fly-g1 analyze <study dir | bag ...> [--out DIR] [--no-images]
fly-g1 report [<study dir | bag ...>] [--out DIR] [--no-images]       (default: results/study)
fly-g1 render <bag | study dir> [--run RUN_ID] [--time T ...] [--out frame.png] [--video out.mp4|out.gif]
fly-g1 render <study dir> --atlas [--out atlas.png]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

DEFAULT_STUDY = "results/study"


def _print_headline(summary: dict[str, Any]) -> None:
    den = summary["denominators"]
    print(f"{'macro':<22}{'this study':>16}{'paper':>12}")
    for item in summary["paper_comparison"]:
        v = item["value"]
        text = (
            "nan"
            if v is None or (isinstance(v, float) and v != v)
            else (f"{v:.3f}" if isinstance(v, float) else str(v))
        )
        if item["name"] in den:
            text += f"/{den[item['name']]}"
        print(f"{item['name']:<22}{text:>16}{item['paper']!s:>12}")
    z = summary["z"]
    print(
        f"logged z over {z['z_calls']} intact t_graph calls: max |z| = {z['z_max_abs']}, "
        f"fraction z == 0: {z['z_zero_fraction']}"
    )


def run_notes(rows: list[dict[str, Any]]) -> list[str]:
    """One line per run that is incomplete (the bag ends before its episode) or saw interventions."""
    lines = []
    for r in rows:
        where = f"{r['run_id']} ({r['bag']})" if r.get("bag") else r["run_id"]
        if not r.get("complete", True):
            lines.append(f"INCOMPLETE episode {where}: analysed {r['steps']} steps; {r['incomplete']}")
        if r.get("interventions"):
            lines.append(
                f"intervention {r['intervention']} in {where}: {', '.join(r['interventions'])} (calls)"
            )
    return lines


def _print_run_notes(rows: list[dict[str, Any]]) -> None:
    for line in run_notes(rows):
        print(line)


def _print_controllers(summary: dict[str, Any]) -> None:
    """Successes / runs per controller and intervention, the controllers outside the macros marked."""
    uncounted = set(summary.get("uncounted", {}))
    items = []
    for c in summary.get("controllers", []):
        mark = " (not in the macros)" if c["controller"] in uncounted else ""
        items.append(f"{c['controller']}/{c['intervention']} {c['successes']}/{c['runs']}{mark}")
    if items:
        print("successes per controller: " + ", ".join(items))


def _print_figures(figures: dict[str, Any]) -> None:
    for name, item in figures.items():
        print(f"  {name:<16} {item}")


def _analyze(args: argparse.Namespace) -> int:
    from fly_g1_study.pipeline import analyze, default_out

    paths = [Path(p) for p in args.paths]
    out = Path(args.out) if args.out else default_out(paths, "analysis")
    start = time.perf_counter()
    result = analyze(paths, out, images=not args.no_images)
    print(f"{len(result.data.rows)} runs, {len(result.data.probes)} probe states from {result.data.source}")
    _print_run_notes(result.data.rows)
    _print_headline(result.summary)
    _print_controllers(result.summary)
    print("tables: " + ", ".join(str(p) for p in result.tables))
    print("figures:")
    _print_figures(result.figures)
    print(f"done in {time.perf_counter() - start:.1f} s")
    return 0


def _report(args: argparse.Namespace) -> int:
    from fly_g1_study.pipeline import default_out, report

    paths = [Path(p) for p in (args.paths or [DEFAULT_STUDY])]
    out = Path(args.out) if args.out else default_out(paths, "report")
    start = time.perf_counter()
    result, html_path, md_path = report(paths, out, images=not args.no_images)
    _print_headline(result.summary)
    print(f"report: {html_path} and {md_path} ({time.perf_counter() - start:.1f} s)")
    return 0


def _render(args: argparse.Namespace) -> int:
    from fly_g1_study.analysis import load
    from fly_g1_study.render import default_frame_path, episode_source, render_times, render_video

    data = load([Path(args.source)])
    if args.atlas:
        return _render_atlas(data, Path(args.out or "atlas.png"))
    run_id = args.run or data.rows[0]["run_id"]
    row, arrays = episode_source(data, run_id)
    terrain, speed, seed = row["terrain"], float(row["speed"]), row.get("terrain_seed")
    label = f"{row['controller']} {row['intervention']}"
    if args.video:
        out = render_video(terrain, arrays, Path(args.video), speed, label, seed)
        print(f"{run_id}: video {out}")
    if args.time or not args.video:
        from PIL import Image

        times = args.time or [float(arrays["time"][-1])]
        frames = render_times(terrain, arrays, times, label, speed, seed)
        base = Path(args.out) if args.out else default_frame_path(run_id)  # a bag's names: no path
        base.parent.mkdir(parents=True, exist_ok=True)
        for fr in frames:
            path = base if len(frames) == 1 else base.with_name(f"{base.stem}_{fr.time:.2f}s{base.suffix}")
            Image.fromarray(fr.image).save(path)
            print(f"{run_id}: {path} ({fr.caption})")
    return 0


def _render_atlas(data: Any, out: Path) -> int:
    from fly_g1_study.atlas import render_atlas

    path, frames, missing = render_atlas(data, out.with_suffix(".png"))
    for fr in frames:
        print(f"atlas: {fr.caption}")
    if missing:
        print(f"atlas: no recorded episode for {', '.join(missing)}")
    print(f"atlas: {path}")
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add analyze, report and render to the fly-g1 subparsers."""
    an = sub.add_parser("analyze", help="analyse a study directory or episode bags: tables and figures")
    an.add_argument("paths", nargs="+", help="one study directory (results.jsonl ...) or bag directories")
    an.add_argument("--out", default="", help="output directory (default: <study>/analysis or ./analysis)")
    an.add_argument("--no-images", action="store_true", help="skip the rendered state images")
    an.set_defaults(func=_analyze)
    rp = sub.add_parser("report", help="self-contained HTML + Markdown report of a study")
    rp.add_argument("paths", nargs="*", help=f"study directory or bags (default: {DEFAULT_STUDY})")
    rp.add_argument("--out", default="", help="output directory (default: <study>/report or ./report)")
    rp.add_argument("--no-images", action="store_true", help="skip the rendered state images")
    rp.set_defaults(func=_report)
    rd = sub.add_parser("render", help="render recorded states of an episode (PNG frames, GIF/MP4 video)")
    rd.add_argument("source", help="a bag directory / .mcap file, or a study directory (with --run)")
    rd.add_argument("--run", default="", help="run id in a study directory (default: its first run)")
    rd.add_argument("--time", type=float, nargs="*", default=[], help="times [s] of PNG frames")
    rd.add_argument(
        "--out",
        default="",
        help="PNG path of the frame(s) (default: ./<run_id>.png, the run id's path characters as _)",
    )
    rd.add_argument(
        "--video", default="", help="write the whole episode as .mp4 (needs ffmpeg writer) or .gif"
    )
    rd.add_argument(
        "--atlas",
        action="store_true",
        help="the terrain atlas of a study directory (one picture per terrain)",
    )
    rd.set_defaults(func=_render)
