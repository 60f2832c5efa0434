"""Re-synchronising the teacher's gait clock to the body (foot touchdowns), for clock-free students.

The reference walker's two-foot phase runs on the wall clock from the episode start, whatever the body
does. Under student control the body's gait drifts against it, and then the labels ask for the swing of a
foot that is still in stance: a clock-free student can only average them (shorter steps, slower walking).
With ``phase_sync`` the teacher's clock is re-set at every touchdown of a foot to the phase at which that
foot touches down in the teacher's own gait (measured once per worker from teacher-only episodes), so the
labels follow the body the student sees.

Foot contact = any active MuJoCo contact of that foot's collision capsules (``robot.yaml`` prefixes
``left_foot`` / ``right_foot``), read after each policy call (50 Hz).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fly_g1_sim.episode import wrap_angle
from fly_g1_sim.robot import foot_contact_sides


class FootContacts:
    """Which foot touches anything after the latest step, and touchdown (rising edge) detection."""

    def __init__(self) -> None:
        self.previous = (True, True)  # spawn: both feet down, so no touchdown at the first call

    def reset(self) -> None:
        self.previous = (True, True)

    def touchdowns(self, sim: Any) -> tuple[bool, bool]:
        """(left, right) touchdown since the previous call; updates the contact state."""
        sides = foot_contact_sides(sim.data, sim.index)
        now = (bool(np.any(sides == 0)), bool(np.any(sides == 1)))
        down = (now[0] and not self.previous[0], now[1] and not self.previous[1])
        self.previous = now
        return down


def measure_touchdown_phase(
    sim: Any, teacher: Any, terrain: Any, speeds: tuple[float, ...], calls: int
) -> np.ndarray:
    """Circular-mean teacher phase (left, right) at the touchdown of that foot, teacher-only, flat."""
    from fly_g1_sim.joints import NUM_POLICY_JOINTS
    from fly_g1_sim.runner import observe

    samples: list[list[float]] = [[], []]
    contacts = FootContacts()
    for speed in speeds:
        sim.reset(terrain, speed=speed, yaw=0.0)
        teacher.reset()
        contacts.reset()
        prev = np.zeros(NUM_POLICY_JOINTS)
        for t in range(calls):
            obs = observe(sim, t, prev)
            out = teacher.act(obs)
            sim.step(out.targets)
            prev = out.raw_action
            for foot, down in enumerate(contacts.touchdowns(sim)):
                if down and t > 25:  # skip the start-up steps
                    samples[foot].append(float(teacher.phase[foot]))
    if not samples[0] or not samples[1]:
        raise RuntimeError("phase sync: the teacher made no touchdowns in the measuring episodes")
    return np.array([math.atan2(np.mean(np.sin(s)), np.mean(np.cos(s))) for s in samples])


def resync(teacher: Any, touchdown_phase: np.ndarray, down: tuple[bool, bool]) -> None:
    """Set the teacher's clock from a touchdown: the touching foot to its touchdown phase, the other foot
    half a cycle away (the walker's two phases stay anti-phase)."""
    for foot in (0, 1):
        if down[foot]:
            other = 1 - foot
            teacher.phase[foot] = float(touchdown_phase[foot])
            teacher.phase[other] = float(wrap_angle(touchdown_phase[foot] + math.pi))
            return
