"""fly_g1_sim.policy_watch without DDS: when sim_node warns that no policy is answering."""

from __future__ import annotations

import pytest

from fly_g1_sim.policy_watch import PolicyWatch


def test_a_hold_is_warned_after_the_period_then_every_period() -> None:
    watch = PolicyWatch(warn_period=5.0, missed_in_row=3)
    due = [t for t in (0.0, 1.0, 4.9, 5.0, 6.0, 9.9, 10.0, 15.2) if watch.held(t) is not None]
    assert due == [5.0, 10.0, 15.2]


def test_a_warning_says_how_long_the_hold_lasts() -> None:
    watch = PolicyWatch(warn_period=2.0, missed_in_row=0)
    watch.held(10.0)
    assert watch.held(12.5) == pytest.approx(2.5)


def test_a_released_hold_starts_its_period_again() -> None:
    watch = PolicyWatch(warn_period=5.0, missed_in_row=3)
    watch.held(0.0)
    watch.released()
    assert watch.held(6.0) is None and watch.held(11.0) == pytest.approx(5.0)


def test_missed_deadlines_are_warned_from_the_nth_in_a_row() -> None:
    watch = PolicyWatch(warn_period=5.0, missed_in_row=3)
    assert [watch.deadline(False, t) for t in (1.0, 2.0, 3.0)] == [None, None, 3]
    assert [watch.deadline(False, t) for t in (4.0, 7.9, 8.0)] == [None, None, 6]


def test_an_answer_ends_the_run_of_missed_deadlines() -> None:
    watch = PolicyWatch(warn_period=5.0, missed_in_row=2)
    watch.deadline(False, 0.0)
    assert watch.deadline(True, 1.0) is None and watch.missed == 0
    assert watch.deadline(False, 2.0) is None and watch.deadline(False, 3.0) == 2


def test_missed_in_row_0_never_warns() -> None:
    watch = PolicyWatch(warn_period=1.0, missed_in_row=0)
    assert all(watch.deadline(False, float(t)) is None for t in range(20))


def test_the_period_must_be_positive() -> None:
    with pytest.raises(ValueError, match="warn_period"):
        PolicyWatch(warn_period=0.0, missed_in_row=3)
