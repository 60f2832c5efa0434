"""What the recorder does with discovered topics and its messages (fly_g1_sim.bag.recorder), without DDS."""

from __future__ import annotations

import pytest

from fly_g1_sim.bag import BagError
from fly_g1_sim.bag.recorder import (
    NewTopic,
    RecorderCore,
    SkippedTopic,
    TopicFilter,
    TopicSelection,
    parse_custom_data,
)
from fly_g1_sim.bag.writer import BagWriter, WriterOptions
from fly_g1_sim.rosmsg import InterfaceError

RELIABLE = [{"reliability": "reliable", "durability": "volatile"}]
TYPES = {"std_msgs/msg/String": str, "fly_g1_msgs/msg/EpisodeEvent": dict}


def resolve(type_str: str) -> type:
    if type_str not in TYPES:
        raise InterfaceError(f"unknown type '{type_str}'")
    return TYPES[type_str]


def selection(**filter_args) -> TopicSelection:
    return TopicSelection(TopicFilter(**filter_args), resolve)


def test_a_topic_without_publishers_is_decided_later() -> None:
    s = selection()
    assert s.choose("/chatter", ["std_msgs/msg/String"], []) is None and s.wants("/chatter")


def test_a_published_topic_is_recorded_with_its_first_type_and_profiles() -> None:
    choice = selection().choose("/chatter", ["std_msgs/msg/String", "other/msg/X"], RELIABLE)
    assert choice == NewTopic("/chatter", "std_msgs/msg/String", str, RELIABLE)


def test_a_recorded_topic_is_not_wanted_again() -> None:
    s = selection()
    s.choose("/chatter", ["std_msgs/msg/String"], RELIABLE)
    assert not s.wants("/chatter")


def test_an_unresolvable_type_is_skipped_for_good() -> None:
    s = selection()
    choice = s.choose("/odd", ["odd_msgs/msg/Odd"], RELIABLE)
    assert isinstance(choice, SkippedTopic) and "odd_msgs/msg/Odd" in choice.reason and not s.wants("/odd")


def test_a_missing_schema_is_skipped_too() -> None:
    def no_schema(type_str: str) -> type:
        raise BagError(f"no schema for {type_str}")

    choice = TopicSelection(TopicFilter(), no_schema).choose("/chatter", ["std_msgs/msg/String"], RELIABLE)
    assert isinstance(choice, SkippedTopic)


def test_the_filter_decides_what_is_wanted() -> None:
    s = selection(all=False, topics=("/fly_g1/events",))
    assert (s.wants("/fly_g1/events"), s.wants("/chatter")) == (True, False)


def test_custom_data_items_become_a_mapping() -> None:
    assert parse_custom_data(["controller=t_graph", "", "note=a=b"]) == {
        "controller": "t_graph",
        "note": "a=b",
    }


@pytest.mark.parametrize("item", ["novalue", "=value"])
def test_custom_data_item_without_key_and_value_is_refused(item: str) -> None:
    with pytest.raises(BagError, match="KEY=VALUE"):
        parse_custom_data([item])


def test_stats_line_counts_messages_and_topics(tmp_path) -> None:
    core = RecorderCore(BagWriter(tmp_path / "bag", WriterOptions()), queue_size=10)
    core.add_topic("/t", "std_msgs/msg/String", RELIABLE)
    core.offer("/t", b"\x00\x01\x00\x00\x01\x00\x00\x00\x00\x00\x00\x00", 10**9)
    core.close()
    line = core.stats_line(3)  # the high-water mark depends on the writer thread's timing
    assert line.startswith("received 1, written 1, dropped 0, queued 0 (max ") and line.endswith(
        " on 3 topics"
    )
