"""The study's figures (matplotlib, Agg): one function per figure, each returns the PNG path it wrote.

A function whose input is missing from the study (no probes, no matching run, no core arrays) raises
:class:`FigureSkippedError` with the reason; :func:`all_figures` turns those into notes for the report.
Choices (terrains, speeds, times) come from ``config/analysis.yaml``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm

from fly_g1_study.analysis import StudyData, analysis_config, probe_deltas, reset_fall_times

DPI = 120
CLASS_COLOURS = {"DN": "#1f77b4", "IN": "#2ca02c", "MN": "#d62728"}


class FigureSkippedError(RuntimeError):
    """The figure's data is not in this study (message says what is missing)."""


def _save(fig: plt.Figure, out_dir: Path, name: str) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{name}.png"
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return path


def _display(terrain: str) -> str:
    return str(analysis_config().display_names.get(terrain, terrain))


def _terrains(data: StudyData) -> list[str]:
    from fly_g1_sim.terrain import terrain_names

    present = {r["terrain"] for r in data.rows}
    return [t for t in terrain_names() if t in present]


def _nominal_run(data: StudyData, terrain: str, speed: float, intervention: str = "intact") -> dict[str, Any]:
    row = data.find(
        controller="t_graph", intervention=intervention, terrain=terrain, speed=speed, yaw_offset=0.0
    )
    if row is None or not data.has_episode(row["run_id"]):
        raise FigureSkippedError(
            f"no recorded {intervention} t_graph episode on {terrain} at {speed} m/s, yaw 0"
        )
    return row


# ---------------------------------------------------------------------------------------------- outcomes


def reference_label(data: StudyData) -> str:
    """The reference's title from the study's protocol.json (kind r1 | fastsac; older studies: fastsac)."""
    from fly_g1_policy.controllers import controller_label

    return controller_label(data.protocol.get("checkpoints", {}).get("reference", {}).get("kind", "fastsac"))


def outcomes_heatmap(data: StudyData, out_dir: Path) -> Path:
    """Terrain x speed success counts / yaw conditions for t_graph, reference and reset."""
    terrains = _terrains(data)
    speeds = sorted({float(r["speed"]) for r in data.rows})
    if not terrains:
        raise FigureSkippedError("no runs")
    panels = [
        ("T_graph (intact)", {"controller": "t_graph", "intervention": "intact"}),
        (reference_label(data), {"controller": "reference"}),
        ("T_graph, h = 0 every call", {"controller": "t_graph", "intervention": "reset"}),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(13, 0.55 * len(terrains) + 1.8), sharey=True)
    for ax, (title, match) in zip(axes, panels, strict=True):
        frac = np.full((len(terrains), len(speeds)), np.nan)
        for i, t in enumerate(terrains):
            for j, v in enumerate(speeds):
                rows = data.select(terrain=t, speed=v, **match)
                if rows:
                    k = sum(bool(r["success"]) for r in rows)
                    frac[i, j] = k / len(rows)
                    ax.text(j, i, f"{k}/{len(rows)}", ha="center", va="center", fontsize=10)
                else:
                    ax.text(j, i, "–", ha="center", va="center", color="0.5")
        im = ax.imshow(frac, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
        ax.set_xticks(range(len(speeds)), [f"{v:.1f}" for v in speeds])
        ax.set_xlabel("forward command v (m/s)")
        ax.set_title(title)
    axes[0].set_yticks(range(len(terrains)), [_display(t) for t in terrains])
    fig.colorbar(im, ax=axes, fraction=0.025, label="success fraction")
    fig.suptitle("All planned condition outcomes (successes / initial-yaw conditions)")
    return _save(fig, out_dir, "outcomes")


# ---------------------------------------------------------------------------------------------- interventions


def interventions(data: StudyData, out_dir: Path) -> Path:
    """(a) Delta of the six substitutions at all probe states, maxima in red; (b) reset termination times."""
    cfg = analysis_config()
    kinds = list(cfg.probe_kinds)
    deltas = [probe_deltas(data, k) for k in kinds]
    falls = reset_fall_times(data)
    if not any(d.size for d in deltas) and not falls.size:
        raise FigureSkippedError("no probes and no reset runs")
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.2), gridspec_kw={"width_ratios": [2.2, 1]})
    labels = [cfg.probe_labels.get(k, k) for k in kinds]
    present = [(i, d) for i, d in enumerate(deltas) if d.size]
    if present:
        a.boxplot(
            [d for _, d in present],
            positions=[i for i, _ in present],
            orientation="horizontal",
            whis=1.5,
            widths=0.6,
        )
        for i, d in present:
            a.plot([d.max()], [i], marker="|", color="red", markersize=18, markeredgewidth=2.5)
    a.set_yticks(range(len(kinds)), labels)
    a.set_ylim(-0.7, len(kinds) - 0.3)
    a.set_xlabel("raw-action difference Δ = ||π(I(ξ)) − π(ξ)||∞")
    a.set_title(f"(a) one-step substitutions at {len(data.probes)} probe states")
    if falls.size:
        rng = np.random.default_rng(0)
        b.boxplot([falls], orientation="vertical", widths=0.5)
        b.scatter(1 + rng.uniform(-0.12, 0.12, falls.size), falls, s=18, color="black", zorder=3)
    b.set_xticks([1], ["h = 0 before every call"])
    b.set_ylabel("termination time (s)")
    b.set_title(f"(b) {falls.size} motor-state-reset episodes")
    fig.suptitle("What changes the deployed controller?")
    return _save(fig, out_dir, "interventions")


# ---------------------------------------------------------------------------------------------- traces


def forward_traces(data: StudyData, out_dir: Path) -> Path:
    """Forward position x(t) - x(0) at the configured speed (yaw 0), with the commanded v t line."""
    cfg = analysis_config().traces
    v = float(cfg.speed)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    drawn = 0
    t_end = 0.0
    for terrain in cfg.terrains:
        try:
            row = _nominal_run(data, terrain, v)
        except FigureSkippedError:
            continue
        arr = data.episode(row["run_id"])
        x = arr["base_pos"][:, 0] - arr["base_pos"][0, 0]
        ax.plot(arr["time"], x, label=_display(terrain))
        t_end = max(t_end, float(arr["time"][-1]))
        drawn += 1
    if not drawn:
        plt.close(fig)
        raise FigureSkippedError(f"no intact t_graph episodes at {v} m/s, yaw 0 on {cfg.terrains}")
    from fly_g1_sim.episode import load_protocol

    t_end = max(t_end, load_protocol().duration_s)
    ax.plot([0, t_end], [0, v * t_end], color="0.6", lw=2, zorder=0, label=f"commanded v t (v = {v} m/s)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("forward position Δx (m)")
    ax.legend()
    ax.set_title(f"Forward position at {v} m/s, nominal yaw (traces end at termination)")
    return _save(fig, out_dir, "traces")


def trajectories(data: StudyData, out_dir: Path) -> Path:
    """x-y trajectories of the termination / drift cases with the +-3 m corridor and required progress."""
    cfg = analysis_config()
    cases = []
    for terrain, speed in cfg.trajectory_cases:
        try:
            cases.append((terrain, float(speed), _nominal_run(data, terrain, float(speed))))
        except FigureSkippedError:
            continue
    if not cases:
        raise FigureSkippedError(f"none of the trajectory cases {cfg.trajectory_cases} was recorded")
    half = float(cfg.corridor_half_width)
    fig, axes = plt.subplots(len(cases), 1, figsize=(7.5, 2.6 * len(cases)), squeeze=False)
    for ax, (terrain, speed, row) in zip(axes[:, 0], cases, strict=True):
        p = data.episode(row["run_id"])["base_pos"]
        ax.plot(p[:, 0], p[:, 1], color="tab:blue", lw=1.5)
        ax.plot(p[-1, 0], p[-1, 1], "o", color="red")
        for y in (-half, half):
            ax.axhline(y, ls="--", color="0.4", lw=1)
        ax.axvline(p[0, 0] + float(row["required_displacement"]), ls=":", color="0.2", lw=1.5)
        outcome = (
            "success"
            if row["success"]
            else (
                f"terminated ({row['termination_type']}) at {row['termination_time']:.2f} s"
                if row["terminated"]
                else "insufficient progress"
            )
        )
        ax.set_title(
            f"{_display(terrain)}, {speed} m/s: {outcome}; end ({p[-1, 0]:.2f}, {p[-1, 1]:+.2f}) m",
            fontsize=10,
        )
        ax.set_ylabel("y (m)")
        ax.set_ylim(-half - 1, half + 1)
    axes[-1, 0].set_xlabel("x (m)")
    fig.suptitle("Termination and trajectory-deviation cases (yaw 0): dashed y = ±3 m, dotted required Δx")
    fig.tight_layout()
    return _save(fig, out_dir, "trajectories")


# ---------------------------------------------------------------------------------------------- connectome


def connectivity(connectome: Any, out_dir: Path) -> Path:
    """(a) non-zeros of W by source x target class (sum = nnz); (b) by the groups, log colour."""
    from fly_g1_policy.connectome import class_counts, group_counts

    cc, gc = class_counts(connectome), group_counts(connectome)
    names = connectome.class_names
    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 5.6), gridspec_kw={"width_ratios": [1, 1.6]})
    im = a.imshow(np.where(cc > 0, cc, np.nan), cmap="viridis", norm=LogNorm(vmin=max(cc[cc > 0].min(), 1)))
    for i in range(cc.shape[0]):
        for j in range(cc.shape[1]):
            a.text(
                j,
                i,
                f"{cc[i, j]:,}",
                ha="center",
                va="center",
                color="white" if cc[i, j] < cc.max() / 3 else "k",
            )
    a.set_xticks(range(len(names)), names)
    a.set_yticks(range(len(names)), names)
    a.set_xlabel("target class")
    a.set_ylabel("source class")
    a.set_title(f"(a) by class: counts sum to {int(cc.sum()):,}")
    fig.colorbar(im, ax=a, fraction=0.046)
    masked = np.ma.masked_equal(gc, 0)
    im2 = b.imshow(masked, cmap="magma", norm=LogNorm(vmin=1, vmax=max(int(gc.max()), 2)))
    b.set_xlabel("target group")
    b.set_ylabel("source group")
    b.set_title(f"(b) {gc.shape[0]} groups (log colour; empty = 0)")
    gnames = connectome.group_names
    b.set_xticks(range(len(gnames)), gnames, rotation=90, fontsize=5)
    b.set_yticks(range(len(gnames)), gnames, fontsize=5)
    fig.colorbar(im2, ax=b, fraction=0.046, label="non-zeros")
    fig.subplots_adjust(wspace=0.4)
    fig.suptitle("Connectivity of the deployed recurrent matrix W")
    return _save(fig, out_dir, "connectivity")


COUNT_LABELS = {
    "states": "recurrent states",
    "nnz_W": "non-zero W",
    "size_B": "dense input weights",
    "readout_states": "readout states",
    "actuators_total": "actuators",
    "actuators_policy": "policy joints",
    "actuators_held": "fixed-target joints",
}


def core_size(connectome: Any, counts: dict[str, int] | None, out_dir: Path) -> Path:
    """(a) soma projection (x vs z) coloured by class; (b) component counts (log scale)."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.8))
    soma = np.asarray(connectome.soma)
    for cls in connectome.class_names:
        sel = connectome.cls == cls
        a.scatter(
            soma[sel, 0],
            soma[sel, 2],
            s=3,
            alpha=0.6,
            color=CLASS_COLOURS.get(cls),
            label=f"{cls} ({sel.sum():,})",
        )
    a.set_xlabel("soma x")
    a.set_ylabel("soma z")
    a.legend(markerscale=4)
    a.set_title("(a) soma projection by annotation class")
    counts = counts or {"states": connectome.n, "nnz_W": connectome.nnz}
    keys = [k for k in COUNT_LABELS if k in counts]
    vals = [counts[k] for k in keys]
    b.barh(range(len(keys)), vals, color="0.4")
    for i, val in enumerate(vals):
        b.text(val * 1.1, i, f"{val:,}", va="center", fontsize=9)
    b.set_xscale("log")
    b.set_yticks(range(len(keys)), [COUNT_LABELS[k] for k in keys])
    b.set_xlim(1, max(vals) * 20)
    b.invert_yaxis()
    b.set_title("(b) component counts")
    fig.suptitle("The bounded core and its surrounding control resources")
    fig.tight_layout()
    return _save(fig, out_dir, "core_size")


# ---------------------------------------------------------------------------------------------- activity


def core_activity(data: StudyData, out_dir: Path, group_names: Sequence[str] | None = None) -> Path:
    """(a) group means at the configured times; (b) class means every 0.1 s against |z|."""
    cfg = analysis_config()
    act = cfg.activity
    row = _nominal_run(data, act.terrain, float(act.speed))
    arr = data.episode(row["run_id"])
    if "group_means" not in arr or "class_means" not in arr:
        raise FigureSkippedError(f"episode {row['run_id']} has no core arrays (group_means, class_means)")
    hz = float(cfg.policy_hz)
    gm, cm = np.asarray(arr["group_means"]), np.asarray(arr["class_means"])
    n = gm.shape[0]
    call_time = (np.arange(n) + 1) / hz  # group means after call t describe the state at (t + 1) / hz
    times = [float(t) for t in act.group_times]
    idx = [int(np.clip(round(t * hz) - 1, 0, n - 1)) for t in times]
    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 6), gridspec_kw={"width_ratios": [1, 1.6]})
    block = gm[idx].T
    im = a.imshow(block, aspect="auto", cmap="coolwarm", vmin=-np.abs(block).max(), vmax=np.abs(block).max())
    a.set_xticks(range(len(times)), [f"{call_time[k]:.2f} s" for k in idx])
    names = list(group_names) if group_names is not None and len(group_names) == gm.shape[1] else None
    a.set_yticks(range(gm.shape[1]), names or [str(i) for i in range(gm.shape[1])], fontsize=5)
    a.set_title("(a) group-mean activation (shared linear scale)")
    fig.colorbar(im, ax=a, fraction=0.05)
    every = max(1, round(float(act.class_every) * hz))
    sel = np.arange(every - 1, n, every)
    for k, cls in enumerate(("DN", "IN", "MN")[: cm.shape[1]]):
        b.plot(call_time[sel], cm[sel, k], label=f"{cls} mean", color=CLASS_COLOURS.get(cls))
    z = arr.get("z")
    znorm = np.linalg.norm(z, axis=1) if z is not None else arr.get("z_norm")
    if znorm is not None:
        b.plot(
            call_time[sel], np.asarray(znorm)[sel], color="k", ls="--", label="|z| (descending bottleneck)"
        )
    b.set_xlabel("time (s)")
    b.set_ylabel("activation")
    b.legend()
    b.set_title(f"(b) class means every {act.class_every} s")
    fig.suptitle(f"Recorded core activity: {_display(act.terrain)}, {act.speed} m/s, yaw 0")
    return _save(fig, out_dir, "core_activity")


# ---------------------------------------------------------------------------------------------- rendered


def frame_grid(frames: Sequence[Any], out_dir: Path, name: str, title: str, ncols: int) -> Path:
    """A grid of rendered :class:`render.Frame` images, each captioned, under one title."""
    nrows = int(np.ceil(len(frames) / ncols))
    h, w = frames[0].image.shape[:2]
    fig, axes = plt.subplots(nrows, ncols, figsize=(ncols * 4.2, nrows * 4.2 * h / w + 0.6), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for k, (ax, fr) in enumerate(zip(axes.ravel(), frames, strict=False)):
        ax.imshow(fr.image)
        ax.set_title(f"({chr(97 + k)}) " + fr.caption.split(" | ")[0], fontsize=9)
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, out_dir, name)


def rendered_figures(data: StudyData, out_dir: Path) -> dict[str, Path | str]:
    """Atlas, rough sequence, intact-vs-reset frames, slope and stair sequences (PNG path or skip note)."""
    from fly_g1_study import render

    cfg = analysis_config().frames
    out: dict[str, Path | str] = {}
    try:
        render.ensure_gl()
    except render.RenderUnavailableError as exc:
        return {k: f"skipped: {exc}" for k in ("atlas", "rough_sequence", "reset_frames", "slope_stair")}

    def episode_frames(
        terrain: str, speed: float, times: Sequence[float], intervention: str = "intact"
    ) -> list:
        row = _nominal_run(data, terrain, speed, intervention)
        label = _display(terrain) + (" (h = 0)" if intervention == "reset" else "")
        return render.render_times(
            terrain, data.episode(row["run_id"]), times, label, speed, row.get("terrain_seed")
        )

    def attempt(name: str, fn: Callable[[], Path]) -> None:
        try:
            out[name] = fn()
        except FigureSkippedError as exc:
            out[name] = f"skipped: {exc}"

    a = cfg.atlas

    def atlas() -> Path:
        frames = []
        for t in _terrains(data):
            try:
                frames += episode_frames(t, float(a.speed), [float(a.time)])
            except FigureSkippedError:
                continue
        if not frames:
            raise FigureSkippedError(f"no intact t_graph episodes at {a.speed} m/s, yaw 0")
        return frame_grid(
            frames, out_dir, "atlas", f"Terrain atlas at {a.time:.2f} s, {a.speed} m/s, yaw 0", 4
        )

    attempt("atlas", atlas)
    rs = cfg.rough_sequence
    attempt(
        "rough_sequence",
        lambda: frame_grid(
            episode_frames(rs.terrain, float(rs.speed), rs.times),
            out_dir,
            "rough_sequence",
            f"{_display(rs.terrain)} at {rs.speed} m/s, yaw 0",
            4,
        ),
    )
    rm = cfg.reset_matched

    def reset_frames() -> Path:
        intact = episode_frames(rm.terrain, float(rm.speed), rm.times)
        reset = episode_frames(rm.terrain, float(rm.speed), rm.times, "reset")
        frames = [f for pair in zip(intact, reset, strict=True) for f in pair]
        return frame_grid(
            frames, out_dir, "reset_frames", "Matched-time state reset: intact (left) vs h = 0 (right)", 2
        )

    attempt("reset_frames", reset_frames)
    ss = cfg.slope_stair

    def slope_stair() -> Path:
        frames = []
        for t in ss.terrains:
            try:
                frames += episode_frames(t, float(ss.speed), ss.times)
            except FigureSkippedError:
                continue
        if not frames:
            raise FigureSkippedError(f"no slope/stair episodes at {ss.speed} m/s")
        return frame_grid(
            frames,
            out_dir,
            "slope_stair",
            f"Slope and stair interaction at {ss.speed} m/s",
            len(ss.times) * 2,
        )

    attempt("slope_stair", slope_stair)
    return out


# ---------------------------------------------------------------------------------------------- all


def all_figures(
    data: StudyData,
    out_dir: Path,
    connectome: Any | None = None,
    counts: dict[str, int] | None = None,
    images: bool = True,
) -> dict[str, Path | str]:
    """Every figure: name -> PNG path, or a 'skipped: reason' note."""
    out: dict[str, Path | str] = {}
    jobs: list[tuple[str, Callable[[], Path]]] = [
        ("outcomes", lambda: outcomes_heatmap(data, out_dir)),
        ("interventions", lambda: interventions(data, out_dir)),
        ("traces", lambda: forward_traces(data, out_dir)),
        ("trajectories", lambda: trajectories(data, out_dir)),
    ]
    if connectome is not None:
        jobs += [
            ("connectivity", lambda: connectivity(connectome, out_dir)),
            ("core_size", lambda: core_size(connectome, counts, out_dir)),
        ]
    names = connectome.group_names if connectome is not None else None
    jobs.append(("core_activity", lambda: core_activity(data, out_dir, names)))
    for name, fn in jobs:
        try:
            out[name] = fn()
        except FigureSkippedError as exc:
            out[name] = f"skipped: {exc}"
    if images:
        out.update(rendered_figures(data, out_dir))
    return out
