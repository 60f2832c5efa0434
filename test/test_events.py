"""The one event vocabulary (fly_g1_sim.events) against the wire type and the bag readers, without DDS."""

from __future__ import annotations

import re
from pathlib import Path

from fly_g1_sim.bag.episode_events import ENDINGS
from fly_g1_sim.events import EpisodeEvent

MSG = Path(__file__).resolve().parents[1] / "fly_g1_msgs" / "msg" / "EpisodeEvent.msg"


def msg_constants() -> dict[str, int]:
    """The ``uint8 NAME=value`` constants of EpisodeEvent.msg."""
    return {m[1]: int(m[2]) for m in re.finditer(r"^uint8 (\w+)=(\d+)$", MSG.read_text(), re.M)}


def test_enum_values_are_the_message_constants() -> None:
    assert {e.name: e.value for e in EpisodeEvent} == msg_constants()


def test_a_recorded_kind_reads_back_as_its_member() -> None:
    assert EpisodeEvent(3) is EpisodeEvent.INSUFFICIENT_PROGRESS and EpisodeEvent.SUCCESS == 2


def test_only_the_three_final_kinds_end_an_episode() -> None:
    assert [e for e in EpisodeEvent if e.ends_episode] == [
        EpisodeEvent.TERMINATION,
        EpisodeEvent.SUCCESS,
        EpisodeEvent.INSUFFICIENT_PROGRESS,
    ]


def test_completion_follows_the_success_flag() -> None:
    assert (EpisodeEvent.completion(True), EpisodeEvent.completion(False)) == (
        EpisodeEvent.SUCCESS,
        EpisodeEvent.INSUFFICIENT_PROGRESS,
    )


def test_bag_endings_are_looked_up_by_the_recorded_int() -> None:
    assert ENDINGS[3] == "insufficient progress" and set(ENDINGS) == {1, 2, 3}
