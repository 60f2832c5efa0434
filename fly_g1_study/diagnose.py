"""Stair diagnostics of an episode (``fly-g1 diagnose``): how the swing feet meet the risers.

Every recorded state of an :class:`~fly_g1_sim.runner.EpisodeRecord` is put back into the episode's model
(positions only: forward kinematics and collision detection) and read with the foot quantities of
:mod:`fly_g1_policy.rl.feet`, with the thresholds of ``config/rl.yaml`` ``feet`` and
``rewards.riser_clearance``:

- *clearance over a riser*: the lowest point of a swing foot (one not touching anything) above the highest
  ground under it or ``lookahead`` ahead of its toe, sampled while the ground ahead rises by more than
  ``rise_min``: p10 and median over the episode (m; NaN when no swing foot met a riser);
- *swing height*: the p90 of the clearance of swing feet over the whole episode (m), risers or not: how
  high the swing goes;
- *stumble calls*: recorded states with a foot contact on a face steeper than ``max_normal_z`` allows;
- *first strike*: the pelvis x (m) at the first such state;
- *heading excursion*: the largest |base yaw - initial yaw| (rad) over the episode.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from fly_g1_policy.rl.feet import Feet, clearance_and_rise, contacts_and_ends
from fly_g1_sim.episode import roll_pitch_yaw, wrap_angle
from fly_g1_sim.runner import EpisodeRecord, Simulator
from fly_g1_sim.terrain import TerrainInstance
from fly_g1_sim.typed_config import load


@dataclass(frozen=True)
class StairDiagnosis:
    """One episode's foot-riser figures (module docstring)."""

    controller: str
    terrain: str
    speed: float
    yaw_offset: float
    ending: str
    """success | insufficient progress | the termination type."""
    end_s: float
    dx_m: float
    riser_samples: int
    """swing-foot states over a riser."""
    clearance_p10_m: float
    clearance_median_m: float
    swing_p90_m: float
    """p90 of every swing-foot clearance of the episode (NaN without a swing foot)."""
    stumble_calls: int
    first_strike_x_m: float
    """NaN without a stumble."""
    max_heading_excursion_rad: float

    def as_dict(self) -> dict[str, object]:
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in asdict(self).items()}


def _thresholds() -> tuple[float, float, float]:
    """(lookahead m, max_normal_z, rise_min m) of ``config/rl.yaml``."""
    cfg = load("rl")
    rise = cfg.rewards["riser_clearance"].params["rise_min"]
    return float(cfg.feet.lookahead), float(cfg.feet.max_normal_z), float(rise)


@dataclass(frozen=True)
class FootTrack:
    """Per recorded state k = 1..n of an episode (n = its calls), per side (left, right)."""

    contact: np.ndarray
    """(n, 2) bool: the foot touches anything."""
    stumble: np.ndarray
    """(n, 2) bool: a contact on a face steeper than ``max_normal_z`` allows."""
    clearance: np.ndarray
    """(n, 2) m (NaN outside the height-query domain)."""
    rise: np.ndarray
    """(n, 2) m: ground ahead of the toe minus ground under the foot."""
    x: np.ndarray
    """(n,) m: pelvis x."""
    yaw: np.ndarray
    """(n + 1,) rad: base yaw of every recorded state, the initial one first."""


def foot_track(
    record: EpisodeRecord, terrain: TerrainInstance, sim: Simulator, lookahead: float, max_normal_z: float
) -> FootTrack:
    """The foot quantities of every recorded state of ``record``, re-posed in ``sim`` on ``terrain`` (the
    instance the episode ran on): positions only, then forward kinematics and collision detection."""
    sim.reset(terrain, speed=record.speed, yaw=record.yaw_offset)
    model, data, ix = sim.model, sim.data, sim.index
    feet = Feet(model, ix)
    yaw = np.array([roll_pitch_yaw(qq)[2] for qq in record.base_quat])
    n = len(record.time) - 1
    contact, stumble = np.zeros((n, 2), dtype=bool), np.zeros((n, 2), dtype=bool)
    clearance, rise = np.zeros((n, 2)), np.zeros((n, 2))
    for k in range(1, n + 1):
        data.qpos[sim._pos] = record.base_pos[k]
        data.qpos[sim._quat] = record.base_quat[k]
        data.qpos[ix.joint_qpos] = record.q[k]
        mujoco.mj_fwdPosition(model, data)
        c, s, ends = contacts_and_ends([feet], [data], max_normal_z)
        low, pts = feet.points(ends, yaw[k : k + 1], lookahead)
        ground = np.asarray(terrain.ground_height(pts[0, :, 0], pts[0, :, 1]), dtype=float)
        cl, r = clearance_and_rise(low, ground[None])
        contact[k - 1], stumble[k - 1], clearance[k - 1], rise[k - 1] = c[0], s[0], cl[0], r[0]
    return FootTrack(contact, stumble, clearance, rise, record.base_pos[1:, 0].copy(), yaw)


def summarise(record: EpisodeRecord, track: FootTrack, rise_min: float) -> StairDiagnosis:
    """The episode's :class:`StairDiagnosis` from its :class:`FootTrack`; ``rise_min`` (m): a riser."""
    over = ~track.contact & (track.rise > rise_min) & np.isfinite(track.clearance)
    clear = track.clearance[over]
    swing = track.clearance[~track.contact & np.isfinite(track.clearance)]
    hit = np.flatnonzero(track.stumble.any(axis=1))
    m = record.metrics
    ending = "success" if m.success else (m.termination_type or "insufficient progress")
    return StairDiagnosis(
        controller=record.controller, terrain=record.terrain, speed=record.speed,
        yaw_offset=record.yaw_offset, ending=ending, end_s=float(record.time[-1] - record.time[0]),
        dx_m=float(m.forward_displacement), riser_samples=int(clear.size),
        clearance_p10_m=float(np.percentile(clear, 10)) if clear.size else math.nan,
        clearance_median_m=float(np.median(clear)) if clear.size else math.nan,
        swing_p90_m=float(np.percentile(swing, 90)) if swing.size else math.nan,
        stumble_calls=int(hit.size), first_strike_x_m=float(track.x[hit[0]]) if hit.size else math.nan,
        max_heading_excursion_rad=float(np.max(np.abs(wrap_angle(track.yaw - track.yaw[0])))),
    )  # fmt: skip


def diagnose(record: EpisodeRecord, terrain: TerrainInstance, sim: Simulator | None = None) -> StairDiagnosis:
    """The figures of ``record`` (run on ``terrain``) with the thresholds of ``config/rl.yaml``."""
    lookahead, max_normal_z, rise_min = _thresholds()
    track = foot_track(record, terrain, sim or Simulator(terrain), lookahead, max_normal_z)
    return summarise(record, track, rise_min)


HEADER = (
    "| controller | v (m/s) | yaw (rad) | ends at (s) | dx (m) | calls with a stumble "
    "| first stumble at x (m) | swing clearance over risers p10 / median (m) | swing height p90 (m) "
    "| max heading excursion (rad) |"
)


def table_row(d: StairDiagnosis) -> str:
    """One Markdown row of :data:`HEADER`."""

    def f(v: float, fmt: str) -> str:
        return "-" if math.isnan(v) else format(v, fmt)

    return (
        f"| {d.controller} | {d.speed} | {d.yaw_offset:+.3f} | {d.end_s:.2f} ({d.ending}) | {d.dx_m:.2f} "
        f"| {d.stumble_calls} | {f(d.first_strike_x_m, '.2f')} | {f(d.clearance_p10_m, '+.3f')} / "
        f"{f(d.clearance_median_m, '+.3f')} | {f(d.swing_p90_m, '.3f')} | {d.max_heading_excursion_rad:.2f} |"
    )
