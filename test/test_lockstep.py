"""sim_node's episode state machine (fly_g1_sim.lockstep) without DDS: a scripted simulator and a recorder
of what would be published."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from fly_g1_sim.episode import load_protocol
from fly_g1_sim.events import EpisodeEvent
from fly_g1_sim.input_ranges import input_ranges
from fly_g1_sim.lockstep import LockstepCore, TargetsVerdict, reset_problems

PROTOCOL = dataclasses.replace(load_protocol(), policy_calls=5, duration_s=0.1, success_factor=1.0)
"""5 calls of 0.02 s; success needs dx >= speed x 0.1 s."""
DT = 0.02
TERRAIN = SimpleNamespace(name="flat", seed=None)


class FakeSim:
    """Moves ``dx_per_step`` [m] per step; terminates with ``term`` from step ``term_at`` on."""

    def __init__(self, dx_per_step: float = 0.1, term_at: int | None = None, term: str = "height") -> None:
        self.dx, self.term_at, self.term = dx_per_step, term_at, term
        self.time, self.x, self.steps, self.terrain = 0.0, 0.0, 0, TERRAIN
        self.stepped_with: list[np.ndarray] = []
        self.gains: list[tuple] = []

    def reset(self, terrain, speed: float, yaw: float, seed: int, perturbation=None) -> None:
        self.terrain, self.time, self.x, self.steps = terrain, 0.0, 0.0, 0
        self.perturbation = perturbation

    def set_gains(self, kp=None, kd=None) -> None:
        self.gains.append((kp, kd))

    def base_pos(self) -> np.ndarray:
        return np.array([self.x, 0.0, 0.75])

    def step(self, targets: np.ndarray) -> None:
        self.stepped_with.append(np.array(targets))
        self.steps += 1
        self.time = self.steps * DT
        self.x += self.dx

    def termination(self, protocol) -> str | None:
        return self.term if self.term_at is not None and self.steps >= self.term_at else None


class Published:
    """What the core asked to publish, in order: ("observation", step, sim time), ("event", kind, reason),
    ("command", speed), ("terrain",)."""

    def __init__(self) -> None:
        self.core: LockstepCore | None = None
        self.items: list[tuple] = []

    def observation(self) -> None:
        self.items.append(("observation", self.core.step, self.core.sim.time))

    def event(self, kind: EpisodeEvent, reason: str) -> None:
        self.items.append(("event", kind, reason))

    def command(self, speed: float) -> None:
        self.items.append(("command", speed))

    def terrain(self) -> None:
        self.items.append(("terrain",))

    def events(self) -> list[EpisodeEvent]:
        return [item[1] for item in self.items if item[0] == "event"]

    def observations(self) -> list[int]:
        return [item[1] for item in self.items if item[0] == "observation"]


def make_core(
    sim: FakeSim | None = None,
    *,
    lockstep: bool = True,
    max_steps: int = 5,
    end_on_termination: bool = True,
    paused: bool = False,
    hold_for_policy: bool = False,
) -> tuple[LockstepCore, Published]:
    out = Published()
    core = LockstepCore(
        sim or FakeSim(), PROTOCOL, out, lockstep=lockstep, max_steps=max_steps,
        end_on_termination=end_on_termination, paused=paused, hold_for_policy=hold_for_policy,
    )  # fmt: skip
    out.core = core
    core.reset(TERRAIN, 0.5, 0.0, 0)
    return core, out


def answer(core: LockstepCore, q: float = 0.1) -> TargetsVerdict:
    """Targets (all ``q`` rad) answering the current observation."""
    return core.on_targets(core.step, core.obs_stamp, np.full(29, q), None, None)


def run_to_end(core: LockstepCore) -> list[str | None]:
    return [core.advance() for _ in range(core.max_steps)]


def test_reset_publishes_command_event_observation_terrain_in_order() -> None:
    _, out = make_core()
    assert [item[0] for item in out.items] == ["command", "event", "observation", "terrain"]
    assert out.items[0] == ("command", 0.5) and out.items[1][1] is EpisodeEvent.RESET


def test_advance_steps_once_then_publishes_the_new_state() -> None:
    core, out = make_core()
    out.items.clear()
    core.advance()
    assert core.sim.steps == 1 and out.items == [("observation", 1, pytest.approx(DT))]


def test_observation_stamp_is_the_sim_time_in_ns() -> None:
    core, _ = make_core()
    core.advance()
    assert core.obs_stamp == (0, 20_000_000)


def test_spawn_targets_are_held_until_a_policy_answers() -> None:
    core, _ = make_core()
    core.advance()
    assert np.array_equal(core.sim.stepped_with[0], core.targets) and not core.answered()


def test_accepted_targets_drive_the_next_step() -> None:
    core, _ = make_core()
    assert answer(core, 0.3) is TargetsVerdict.ACCEPTED and core.answered()
    core.advance()
    assert np.all(core.sim.stepped_with[0] == 0.3)


def test_lockstep_drops_and_counts_an_answer_to_another_observation() -> None:
    core, _ = make_core()
    core.advance()
    verdict = core.on_targets(0, (0, 0), np.full(29, 0.3), None, None)
    assert verdict is TargetsVerdict.STALE and core.stale == 1 and not np.all(core.targets == 0.3)


@pytest.mark.parametrize("ended", [True, False], ids=["after_the_end", "mid_episode"])
def test_after_a_reset_no_targets_of_the_previous_episode_are_taken(ended: bool) -> None:
    """Reused across episodes (the study's live graph): an answer to an observation of episode k that
    arrives after the reset to episode k+1 is stale, the spawn targets are held until call 0 of the new
    episode is answered, and that answer drives its first step."""
    core, _ = make_core()
    for _ in range(core.max_steps if ended else 2):
        assert answer(core, 0.3) is TargetsVerdict.ACCEPTED
        core.advance()
    late = (core.step, core.obs_stamp)  # the previous episode's last observation
    assert core.done is ended
    core.reset(TERRAIN, 0.8, 0.05, 0)
    spawn = core.targets.copy()
    assert not core.answered() and not np.all(spawn == 0.3)
    stale = core.stale
    assert core.on_targets(*late, np.full(29, 0.3), None, None) is TargetsVerdict.STALE
    assert core.stale == stale + 1 and np.array_equal(core.targets, spawn) and not core.answered()
    assert answer(core, 0.4) is TargetsVerdict.ACCEPTED and core.answered()
    steps_before = len(core.sim.stepped_with)
    core.advance()
    assert np.all(core.sim.stepped_with[steps_before] == 0.4) and core.step == 1


def test_realtime_accepts_targets_of_any_observation() -> None:
    core, _ = make_core(lockstep=False)
    core.advance()
    assert core.on_targets(0, (0, 0), np.full(29, 0.3), None, None) is TargetsVerdict.ACCEPTED


def test_gains_are_set_only_when_the_targets_carry_them() -> None:
    core, _ = make_core()
    before = len(core.sim.gains)
    answer(core)
    core.on_targets(core.step, core.obs_stamp, np.zeros(29), np.ones(29), None)
    assert len(core.sim.gains) == before + 1


def test_full_length_with_enough_displacement_is_success() -> None:
    core, out = make_core(FakeSim(dx_per_step=0.1))
    endings = run_to_end(core)
    assert endings == [None] * 4 + ["completed"] and out.events()[-1] is EpisodeEvent.SUCCESS


def test_full_length_without_enough_displacement_is_insufficient_progress() -> None:
    core, out = make_core(FakeSim(dx_per_step=0.001))
    run_to_end(core)
    assert out.events()[-1] is EpisodeEvent.INSUFFICIENT_PROGRESS


def test_an_episode_shorter_than_the_protocol_is_never_success() -> None:
    core, out = make_core(FakeSim(dx_per_step=1.0), max_steps=3)
    run_to_end(core)
    assert out.events()[-1] is EpisodeEvent.INSUFFICIENT_PROGRESS


def test_termination_ends_the_episode_with_its_type() -> None:
    core, out = make_core(FakeSim(term_at=2, term="orientation"))
    endings = run_to_end(core)
    final = [item for item in out.items if item[0] == "event"][-1]
    assert endings[:2] == [None, "orientation"] and final[1:] == (EpisodeEvent.TERMINATION, "orientation")


def test_after_the_end_a_period_republishes_without_stepping() -> None:
    core, out = make_core(FakeSim(term_at=1))
    core.advance()
    out.items.clear()
    core.advance()
    assert core.sim.steps == 1 and out.items == [("observation", 1, pytest.approx(DT))]


def test_targets_after_the_end_are_ignored() -> None:
    core, _ = make_core(FakeSim(term_at=1))
    core.advance()
    assert answer(core) is TargetsVerdict.OVER


def test_termination_without_ending_is_announced_once_and_fails_the_episode() -> None:
    core, out = make_core(FakeSim(dx_per_step=1.0, term_at=1), end_on_termination=False)
    run_to_end(core)
    assert out.events() == [
        EpisodeEvent.RESET, EpisodeEvent.TERMINATION, EpisodeEvent.INSUFFICIENT_PROGRESS
    ]  # fmt: skip


def test_unlimited_episode_never_ends_by_length() -> None:
    core, out = make_core(max_steps=0)
    for _ in range(20):
        core.advance()
    assert not core.done and out.events() == [EpisodeEvent.RESET]


def test_step_request_counts_its_periods() -> None:
    core, _ = make_core(paused=True)
    request = core.begin_steps(3)
    for _ in range(3):
        assert core.running()
        core.advance()
    assert not core.running() and core.finish_steps(request) == (True, "advanced 3 of 3 steps, at step 3")


def test_pause_change_cancels_the_step_request() -> None:
    core, _ = make_core(paused=True)
    request = core.begin_steps(3)
    core.advance()
    core.set_pause(True)
    assert core.steps_settled(request) and not core.running()


def test_a_cancelled_step_request_says_so() -> None:
    core, _ = make_core(paused=True)
    request = core.begin_steps(3)
    core.advance()
    core.set_pause(True)
    assert core.finish_steps(request) == (
        False,
        "advanced 1 of 3 steps, at step 1 (cancelled by ~/set_pause or ~/reset)",
    )


def test_reset_cancels_the_step_request() -> None:
    core, _ = make_core(paused=True)
    request = core.begin_steps(3)
    core.reset(TERRAIN, 0.3, 0.0, 0)
    assert core.steps_settled(request) and not core.running()


def test_episode_end_settles_the_step_request() -> None:
    core, _ = make_core(FakeSim(term_at=1), paused=True)
    request = core.begin_steps(3)
    core.advance()
    ok, text = core.finish_steps(request)
    assert not ok and text.endswith("(ended at step 1: height)")


def test_unpausing_at_step_0_republishes_observation_0() -> None:
    core, out = make_core(paused=True)
    out.items.clear()
    core.set_pause(False)
    assert out.observations() == [0]


def test_unpausing_later_publishes_nothing() -> None:
    core, out = make_core(paused=True)
    core.begin_steps(1)
    core.advance()
    out.items.clear()
    core.set_pause(False)
    assert out.items == []


def test_steps_are_refused_unless_paused_and_running() -> None:
    core, _ = make_core()
    assert core.step_refusal().startswith("not paused")
    core.set_pause(True)
    assert core.step_refusal() is None


def test_steps_are_refused_after_the_end() -> None:
    core, _ = make_core(FakeSim(term_at=1), paused=True)
    core.begin_steps(1)
    core.advance()
    assert core.step_refusal() == "episode is over (ended at step 1: height): call ~/reset first"


def test_policy_loss_is_reported_once_until_targets_arrive_again() -> None:
    core, _ = make_core(lockstep=False)
    reports = []
    for _ in range(4):
        core.advance()
        reports.append(core.lost_policy(2))
    assert reports == [None, 2, None, None] and answer(core) is TargetsVerdict.RESUMED


# ------------------------------------------------------------------------------------------ hold for policy
@pytest.mark.parametrize("lockstep", [True, False], ids=["lockstep", "realtime"])
def test_a_held_episode_does_not_run_until_observation_0_is_answered(lockstep: bool) -> None:
    core, _ = make_core(lockstep=lockstep, hold_for_policy=True)
    assert core.held() and not core.running()
    assert answer(core) is TargetsVerdict.STARTED
    assert core.running() and not core.held()
    assert core.advance() is None and core.step == 1
    assert answer(core) is TargetsVerdict.ACCEPTED  # only the first answer starts it


def test_without_the_hold_an_episode_runs_at_once() -> None:
    core, _ = make_core(hold_for_policy=False)
    assert core.running() and not core.held()
    assert answer(core) is TargetsVerdict.ACCEPTED


def test_realtime_targets_of_another_observation_do_not_start_a_held_episode() -> None:
    core, _ = make_core(lockstep=False, hold_for_policy=True)
    verdict = core.on_targets(437, (8, 740000000), np.full(29, 0.1), None, None)  # the previous episode's
    assert verdict is TargetsVerdict.ACCEPTED and core.held() and not core.running()


def test_every_reset_holds_the_episode_again() -> None:
    core, _ = make_core(hold_for_policy=True)
    answer(core)
    core.advance()
    core.reset(TERRAIN, 0.3, 0.0, 0)
    assert core.held() and not core.running()


def test_a_step_request_advances_a_held_episode_and_starts_it() -> None:
    core, _ = make_core(lockstep=False, paused=True, hold_for_policy=True)
    assert not core.held()  # paused: the user drives it
    request = core.begin_steps(2)
    assert core.running()
    core.advance()
    core.advance()
    assert core.steps_settled(request) and core.started
    core.set_pause(False)
    assert core.running() and not core.held()


# ------------------------------------------------------------------------------------------ second policy
def from_source(core: LockstepCore, source: str, q: float = 0.1) -> TargetsVerdict:
    return core.on_targets(core.step, core.obs_stamp, np.full(29, q), None, None, source)


def test_lockstep_rejects_and_counts_targets_of_a_second_source() -> None:
    core, _ = make_core()
    assert from_source(core, "/policy_node pid 1", 0.1) is TargetsVerdict.ACCEPTED
    assert from_source(core, "/policy_node pid 2", 0.7) is TargetsVerdict.FOREIGN
    core.advance()
    assert from_source(core, "/policy_node pid 2", 0.7) is TargetsVerdict.FOREIGN
    assert from_source(core, "/policy_node pid 1", 0.2) is TargetsVerdict.ACCEPTED
    core.advance()
    assert core.foreign == 2
    np.testing.assert_array_equal(core.sim.stepped_with[-1], np.full(29, 0.2))  # never the second one's


def test_a_reset_lets_a_new_source_drive_the_next_episode() -> None:
    core, _ = make_core()
    from_source(core, "a")
    core.reset(TERRAIN, 0.5, 0.0, 0)
    assert from_source(core, "b") is TargetsVerdict.ACCEPTED and core.source == "b"


def test_realtime_takes_targets_of_any_source() -> None:
    core, _ = make_core(lockstep=False)
    assert from_source(core, "a") is TargetsVerdict.ACCEPTED
    assert from_source(core, "b") is TargetsVerdict.ACCEPTED and core.foreign == 0


def test_reset_request_problems_name_each_bad_field() -> None:
    problems = reset_problems("lava", 99.0, 0.0, input_ranges())
    assert len(problems) == 2 and "lava" in problems[0] and "speed" in problems[1]


def test_valid_reset_request_has_no_problems() -> None:
    assert reset_problems("flat", 0.5, 0.05, input_ranges()) == []
