"""The one episode of a bag: its RESET and final events, and stamp -> step."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from fly_g1_sim.bag import BagError
from fly_g1_sim.bag.episode_events import (
    ENDINGS,
    INTERVENTION_END,
    INTERVENTION_START,
    RESET,
    TERMINATION,
    episode_bounds,
    stamp_step,
)
from test_support.rosenv import require_ros


def _ev(kind: int, step: int = 0) -> SimpleNamespace:
    return SimpleNamespace(kind=kind, step=step)


def test_the_bounds_are_the_reset_and_the_first_final_event() -> None:
    reset, end = episode_bounds([_ev(4), _ev(RESET), _ev(5), _ev(2, 600), _ev(1, 601)], "b")
    assert reset.kind == RESET and (end.kind, end.step) == (2, 600)


@pytest.mark.parametrize(
    "kinds", [[], [RESET], [TERMINATION], [RESET, RESET, TERMINATION], [RESET, 4, 5]], ids=str
)
def test_a_bag_without_one_reset_and_a_final_event_is_named_in_the_error(kinds: list[int]) -> None:
    with pytest.raises(BagError, match=r"bag 'runs/x\.mcap'.*one RESET"):
        episode_bounds([_ev(k) for k in kinds], "runs/x.mcap")


def test_stamps_round_to_the_nearest_policy_step() -> None:
    assert stamp_step(SimpleNamespace(sec=1, nanosec=20_000_000), 50.0) == 51
    assert stamp_step(SimpleNamespace(sec=0, nanosec=19_999_999), 50.0) == 1
    assert stamp_step(SimpleNamespace(sec=12, nanosec=0), 50.0) == 600


def test_the_kinds_are_the_message_constants() -> None:
    require_ros()
    import fly_g1_msgs.msg as msg

    ev = msg.EpisodeEvent
    assert (RESET, TERMINATION) == (ev.RESET, ev.TERMINATION)
    assert set(ENDINGS) == {ev.TERMINATION, ev.SUCCESS, ev.INSUFFICIENT_PROGRESS}
    assert (INTERVENTION_START, INTERVENTION_END) == (ev.INTERVENTION_START, ev.INTERVENTION_END)


def test_an_event_built_by_the_nodes_helper_reads_back_at_its_step() -> None:
    require_ros()
    import fly_g1_msgs.msg as msg

    from fly_g1_sim.bridge import episode_event

    ev = msg.EpisodeEvent
    args = ("upstairs", 0.5, -0.05, 7)
    reset = episode_event(ev, ev.RESET, "", *args, 0, 0.0)
    end = episode_event(ev, ev.TERMINATION, "height", *args, 348, 6.96)
    got_reset, got_end = episode_bounds([reset, end], "b")
    assert (got_reset.terrain, got_reset.speed, got_reset.yaw_offset, got_reset.seed) == args
    assert (got_end.reason, got_end.step) == ("height", 348)
    assert stamp_step(got_end.header.stamp, 50.0) == 348 and got_end.time == 6.96
