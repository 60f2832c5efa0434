"""fly_g1_study.bag_episode.split_episodes without DDS: a bag of several episodes of one live graph cut
into its episodes per topic, whatever the order across topics."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from fly_g1_sim.bag.episode_events import INTERVENTION_START, RESET
from fly_g1_sim.bridge import TOPIC_CORE_STATE, TOPIC_EVENTS, TOPIC_JOINT_STATES, TOPIC_ODOM, TOPIC_TARGETS
from fly_g1_sim.events import EpisodeEvent
from fly_g1_study.bag_episode import split_episodes
from fly_g1_study.records import RecordError

HZ = 50.0
END = int(EpisodeEvent.INSUFFICIENT_PROGRESS)


def ev(kind: int, step: int = 0, episode: int = 0) -> tuple[str, SimpleNamespace]:
    return TOPIC_EVENTS, SimpleNamespace(kind=int(kind), step=step, episode=episode)


def obs(topic: str, step: int, episode: int) -> tuple[str, SimpleNamespace]:
    """An observation part stamped at ``step`` / 50 Hz (tagged with its true episode for the checks)."""
    ns = round(step / HZ * 1e9)
    stamp = SimpleNamespace(sec=ns // 10**9, nanosec=ns % 10**9)
    return topic, SimpleNamespace(header=SimpleNamespace(stamp=stamp), episode=episode)


def call(topic: str, step: int, episode: int) -> tuple[str, SimpleNamespace]:
    return topic, SimpleNamespace(step=step, episode=episode)


def episode_messages(episode: int, steps: int, resend_0: int = 1) -> dict[str, list]:
    """Per topic, what one episode of ``steps`` calls publishes, in publication order (observation 0
    sent ``resend_0`` times, the answer to the final observation included)."""
    states = [0] * resend_0 + list(range(1, steps + 1))
    return {
        TOPIC_EVENTS: [ev(RESET, 0, episode), ev(END, steps, episode)],
        TOPIC_JOINT_STATES: [obs(TOPIC_JOINT_STATES, k, episode) for k in states],
        TOPIC_ODOM: [obs(TOPIC_ODOM, k, episode) for k in states],
        TOPIC_TARGETS: [call(TOPIC_TARGETS, k, episode) for k in states],
        TOPIC_CORE_STATE: [call(TOPIC_CORE_STATE, k, episode) for k in states],
    }


def interleave(per_topic: dict[str, list], shift: dict[str, int]) -> list:
    """Each topic's messages in order, the topics merged with topic t delayed by ``shift[t]`` slots (the
    recorder takes its subscriptions in any order and lags on some)."""
    timed = [
        (i + shift.get(topic, 0), n, m)
        for n, (topic, ms) in enumerate(per_topic.items())
        for i, m in enumerate(ms)
    ]
    return [m for _, _, m in sorted(timed, key=lambda x: (x[0], x[1]))]


def group_bag(lengths: list[int], shift: dict[str, int]) -> list:
    per_topic: dict[str, list] = {}
    for e, steps in enumerate(lengths):
        for topic, ms in episode_messages(e, steps, resend_0=2 if e else 3).items():
            per_topic.setdefault(topic, []).extend(ms)
    return interleave(per_topic, shift)


@pytest.mark.parametrize(
    "shift",
    [{}, {TOPIC_EVENTS: 40}, {TOPIC_JOINT_STATES: 25, TOPIC_TARGETS: 60}, {TOPIC_EVENTS: -30, TOPIC_ODOM: 9}],
    ids=["in_order", "events_late", "states_and_targets_late", "events_early"],
)
def test_every_message_goes_to_its_own_episode(shift: dict[str, int]) -> None:
    lengths = [30, 7, 12]
    episodes = split_episodes(group_bag(lengths, shift), "g")
    assert len(episodes) == 3
    for e, (ep, steps) in enumerate(zip(episodes, lengths, strict=True)):
        assert ep.reset.episode == e and (ep.end.step, ep.end.episode) == (steps, e)
        for topic, by_step in ep.by_step.items():
            assert sorted(by_step) == list(range(steps + 1)), (e, topic)
            assert {m.episode for m in by_step.values()} == {e}, (e, topic)


def test_events_follow_the_latest_reset_and_events_before_the_first_are_dropped() -> None:
    msgs = [ev(INTERVENTION_START, 3, -1), *group_bag([10, 10], {})]
    i = next(k for k, (t, m) in enumerate(msgs) if t == TOPIC_EVENTS and m.kind == RESET and m.episode == 1)
    msgs.insert(i + 1, ev(INTERVENTION_START, 4, 1))
    first, second = split_episodes(msgs, "g")
    assert [e.kind for e in first.events] == [RESET, END]
    assert [(e.kind, e.step) for e in second.events] == [(RESET, 0), (INTERVENTION_START, 4), (END, 10)]


def test_a_cut_bag_leaves_the_last_episode_open_and_short() -> None:
    msgs = group_bag([10, 10], {})
    cut = next(k for k, (t, m) in enumerate(msgs) if t == TOPIC_JOINT_STATES and m.episode == 1) + 20
    msgs = [m for m in msgs[:cut] if not (m[0] == TOPIC_EVENTS and m[1].kind == END and m[1].episode == 1)]
    first, second = split_episodes(msgs, "g")
    assert first.end.step == 10 and second.end is None
    assert 0 < len(second.by_step[TOPIC_JOINT_STATES]) < 11


def test_a_single_episode_bag_is_one_episode() -> None:
    (ep,) = split_episodes(group_bag([5], {}), "g")
    assert ep.end.step == 5 and sorted(ep.by_step[TOPIC_TARGETS]) == list(range(6))


def test_a_bag_without_a_reset_is_an_error_naming_it() -> None:
    msgs = [m for m in group_bag([5], {}) if m[0] != TOPIC_EVENTS]
    with pytest.raises(RecordError, match=r"bag runs/g: no RESET"):
        split_episodes(msgs, "runs/g")


def test_more_runs_on_a_topic_than_resets_is_an_error() -> None:
    msgs = [m for m in group_bag([5, 5], {}) if not (m[0] == TOPIC_EVENTS and m[1].episode == 1)]
    with pytest.raises(RecordError, match=r"/joint_states holds 2 episodes, /fly_g1/events 1 RESET"):
        split_episodes(msgs, "g")


def test_an_episode_whose_states_were_all_lost_leaves_the_others_in_place() -> None:
    """Episode 0's states all lost: the one /joint_states run goes, by bag order, to episode 1."""
    msgs = [m for m in group_bag([5, 20], {}) if not (m[0] == TOPIC_JOINT_STATES and m[1].episode == 0)]
    first, second = split_episodes(msgs, "g")
    assert first.by_step[TOPIC_JOINT_STATES] == {}
    assert sorted(second.by_step[TOPIC_JOINT_STATES]) == list(range(21))


def test_a_run_past_its_episode_end_is_an_error() -> None:
    """Episode 0's states all lost and episode 1's RESET written after all its states: episode 1's
    (longer) run would be taken for episode 0's."""
    msgs = [
        m
        for m in group_bag([5, 20], {TOPIC_EVENTS: 80})
        if not (m[0] == TOPIC_JOINT_STATES and m[1].episode == 0)
    ]
    with pytest.raises(RecordError, match=r"/joint_states of episode 0 reaches step 20, past its end at 5"):
        split_episodes(msgs, "g")


def burst_bag(lengths: list[int]) -> list:
    """A bag of episodes in publication order; length 0: an episode reset again before its step 1 (its
    RESET and observation 0, answered, without a final event), as a burst of ~/reset calls leaves."""
    msgs: list = []
    for e, steps in enumerate(lengths):
        per_topic = episode_messages(e, steps, resend_0=2)
        if steps == 0:
            per_topic[TOPIC_EVENTS] = per_topic[TOPIC_EVENTS][:1]
        msgs += interleave(per_topic, {})
    return msgs


@pytest.mark.parametrize("lengths", [[0, 0, 0, 30], [0, 7, 0, 0, 12], [9, 0, 0, 0, 0, 0, 0, 0, 30, 0]])
def test_episodes_reset_before_their_first_step_leave_the_others_under_their_own_reset(lengths) -> None:
    episodes = split_episodes(burst_bag(lengths), "g")
    assert [ep.reset.episode for ep in episodes] == list(range(len(lengths)))
    for e, (ep, steps) in enumerate(zip(episodes, lengths, strict=True)):
        for topic, by_step in ep.by_step.items():
            assert {m.episode for m in by_step.values()} <= {e}, (e, topic)
            if steps:
                assert sorted(by_step) == list(range(steps + 1)), (e, topic)


def test_targets_of_two_senders_are_marked_on_their_episode() -> None:
    msgs = group_bag([5, 5], {})
    for topic, m in msgs:
        if topic == TOPIC_TARGETS:
            m.header = SimpleNamespace(frame_id=f"/policy_node pid {1 + (m.episode == 1 and m.step >= 2)}")
    first, second = split_episodes(msgs, "g")
    assert first.target_sources == {"/policy_node pid 1"}
    assert second.target_sources == {"/policy_node pid 1", "/policy_node pid 2"}


def test_a_bag_episode_driven_by_two_policies_is_refused_naming_them(tmp_path) -> None:
    from fly_g1_study.bag_episode import read_bag_episodes
    from test_support.episode_bag import write_episode_bag
    from test_support.rosenv import require_ros

    require_ros()
    write_episode_bag(tmp_path / "bag", 20, second_sender_from=3)
    (episode,) = read_bag_episodes(tmp_path / "bag")
    assert isinstance(episode, RecordError)
    assert "come from 2 senders ('', '/policy_node pid 2'): a second policy ran on the graph" in str(episode)


def test_episodes_reset_before_their_first_step_are_left_out_of_the_bag_rows(tmp_path) -> None:
    """A burst of resets (speeds 0.3, 0.3, 0.8) before a 0.5 m/s episode: one row, under its own reset."""
    from fly_g1_study.bag_episode import read_bag_episodes
    from test_support.episode_bag import SPEED, write_episode_bag
    from test_support.rosenv import require_ros

    require_ros()
    write_episode_bag(tmp_path / "bag", 30, resets_before=(0.3, 0.3, 0.8))
    (episode,) = read_bag_episodes(tmp_path / "bag")
    assert not isinstance(episode, RecordError), episode
    row, arrays = episode
    assert row["speed"] == SPEED and row["steps"] == 30 and row["complete"], row
    assert arrays["targets"].shape == (30, 29)
