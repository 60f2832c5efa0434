"""intervention_node's bookkeeping (fly_g1_policy.intervention_events.InterventionEvents) without DDS."""

from __future__ import annotations

from fly_g1_policy.intervention import Applied
from fly_g1_policy.intervention_events import Condition, InterventionEvents
from fly_g1_sim.events import EpisodeEvent

ROUGH = Condition("rough", 0.8, 0.05, 3)


def test_events_carry_no_condition_before_the_first_reset() -> None:
    (start,) = InterventionEvents().on_state(Applied(True, ""), 10, 0.2)
    assert start.condition == Condition()


def test_a_reset_event_sets_the_condition_of_later_events() -> None:
    events = InterventionEvents()
    events.on_episode_event(EpisodeEvent.RESET, ROUGH)
    (start,) = events.on_state(Applied(True, ""), 10, 0.2)
    assert start.condition == ROUGH


def test_other_events_leave_the_condition() -> None:
    events = InterventionEvents()
    events.on_episode_event(EpisodeEvent.RESET, ROUGH)
    events.on_episode_event(EpisodeEvent.TERMINATION, Condition("flat"))
    assert events.condition == ROUGH


def test_a_start_is_reported_at_the_first_call_it_acts_on() -> None:
    (start,) = InterventionEvents().on_state(Applied(False, "zero_input"), 7, 0.14)
    assert (start.kind, start.name, start.step, start.time) == (
        EpisodeEvent.INTERVENTION_START, "zero_input", 7, 0.14
    )  # fmt: skip


def test_a_replaced_substitution_ends_before_the_new_one_starts() -> None:
    events = InterventionEvents()
    events.on_state(Applied(False, "depth_neg"), 5, 0.1)
    changes = events.on_state(Applied(False, "depth_pos"), 8, 0.16)
    assert [(e.kind, e.name) for e in changes] == [
        (EpisodeEvent.INTERVENTION_END, "depth_neg"),
        (EpisodeEvent.INTERVENTION_START, "depth_pos"),
    ]


def test_an_unchanged_state_reports_nothing() -> None:
    events = InterventionEvents()
    events.on_state(Applied(True, ""), 5, 0.1)
    assert events.on_state(Applied(True, ""), 6, 0.12) == []
