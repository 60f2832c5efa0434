"""``fly-g1 diagnose``: the re-posed foot quantities are those of the live simulation, and the summary
reads only swing feet over risers."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from fly_g1_policy.rl.feet import Feet, clearance_and_rise, contacts_and_ends
from fly_g1_sim.controllers_basic import HoldController
from fly_g1_sim.episode import roll_pitch_yaw
from fly_g1_sim.runner import Simulator, run_episode
from fly_g1_sim.terrain import make_terrain
from fly_g1_study.diagnose import FootTrack, foot_track, summarise


class _Probe:
    """Holds the spawn targets and reads the foot quantities of each state it is called at, on a copy of
    the live data put through the same position stage."""

    def __init__(self, sim: Simulator) -> None:
        self.sim, self.inner, self.seen = sim, HoldController(), []
        self.name = self.inner.name

    def reset(self) -> None:
        self.inner.reset()
        self.seen.clear()

    def act(self, obs):
        d = mujoco.MjData(self.sim.model)
        d.qpos[:] = self.sim.data.qpos
        mujoco.mj_fwdPosition(self.sim.model, d)
        feet = Feet(self.sim.model, self.sim.index)
        c, s, ends = contacts_and_ends([feet], [d], 0.5)
        yaw = roll_pitch_yaw(self.sim.base_quat())[2]
        low, pts = feet.points(ends, np.array([yaw]), 0.1)
        g = np.asarray(self.sim.terrain.ground_height(pts[0, :, 0], pts[0, :, 1]), dtype=float)
        self.seen.append((c[0], s[0], clearance_and_rise(low, g[None])[0][0]))
        return self.inner.act(obs)


def test_re_posed_states_give_the_live_foot_quantities() -> None:
    terrain = make_terrain("upstairs")
    sim = Simulator(terrain)
    probe = _Probe(sim)
    record = run_episode(probe, terrain, 0.5, 0.05, simulator=sim, max_calls=40)
    track = foot_track(record, terrain, Simulator(terrain), lookahead=0.1, max_normal_z=0.5)
    live = probe.seen[1:]  # the probe sees states 0..n-1 before each call; the track states 1..n
    n = len(live)
    assert n > 10
    np.testing.assert_array_equal(track.contact[:n], np.array([c for c, _, _ in live]))
    np.testing.assert_array_equal(track.stumble[:n], np.array([s for _, s, _ in live]))
    np.testing.assert_allclose(track.clearance[:n], np.array([cl for _, _, cl in live]), atol=1e-12)


def test_the_summary_reads_swing_feet_over_risers_only() -> None:
    record = run_episode(HoldController(), make_terrain("flat"), 0.5, 0.0, max_calls=4)
    n = len(record.time) - 1
    contact = np.zeros((n, 2), dtype=bool)
    contact[:, 1] = True  # the right foot stands throughout
    rise = np.full((n, 2), 0.1)
    rise[0] = 0.0  # no riser ahead at the first state
    clearance = np.array([[0.5, -0.2]] + [[0.01 * k, -0.2] for k in range(1, n)])
    stumble = np.zeros((n, 2), dtype=bool)
    stumble[2, 1] = True
    x = np.arange(n, dtype=float)
    track = FootTrack(contact, stumble, clearance, rise, x, np.zeros(n + 1))
    d = summarise(record, track, rise_min=0.05)
    swing_over = clearance[1:, 0]
    assert d.riser_samples == n - 1
    assert math.isclose(d.clearance_median_m, float(np.median(swing_over)))
    assert d.stumble_calls == 1 and d.first_strike_x_m == 2.0
    assert math.isclose(d.swing_p90_m, float(np.percentile(clearance[:, 0], 90)))
