"""Intervention cores without ROS: the six substitutions, the schedule, validation, the probe (eq. 5) and
the exact start/end bookkeeping (fly_g1_policy.intervention*)."""

from __future__ import annotations

import numpy as np
import pytest

from fly_g1_policy.controllers import default_checkpoint
from fly_g1_policy.intervention import (
    KINDS,
    Applied,
    InterventionError,
    InterventionSchedule,
    default_depth_value,
    substitution,
    valid_kinds,
)
from fly_g1_policy.intervention_events import AppliedTracker, StateChange, transitions
from fly_g1_policy.intervention_probe import ProbeInputs, probe
from fly_g1_policy.t_graph import TGraph

V = 0.5
PERIOD = 0.02


@pytest.fixture(scope="module")
def ckpt():
    from fly_g1_policy.checkpoint import load_checkpoint

    return load_checkpoint(default_checkpoint())


@pytest.fixture
def shapes(ckpt) -> dict[str, tuple[int, ...]]:
    return {k: tuple(v) for k, v in ckpt.input_shapes.items()}


def _p(seed: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=82).astype(np.float32)


def _warm(ckpt, calls: int = 5) -> TGraph:
    tg = TGraph(ckpt)
    for i in range(calls):
        tg.step(_p(i))
    return tg


# ------------------------------------------------------------------------------------ substitutions
def test_depth_substitutions_values(shapes) -> None:
    neg, pos, alt = (substitution(k, shapes, V)["depth"] for k in ("depth_neg", "depth_pos", "depth_alt"))
    assert neg.shape == pos.shape == alt.shape == shapes["depth"]
    assert np.all(neg == -V) and np.all(pos == V)
    d = alt.reshape(shapes["depth"][-2:])
    assert d[0, 0] == V and d[0, 1] == -V and d[1, 0] == -V and d[1, 1] == V
    assert set(np.unique(d)) == {-V, V} and d.sum() == 0.0  # checkerboard, 36 x 32 has even counts


@pytest.mark.parametrize(
    ("kind", "key"), [("zero_upstream", "beta"), ("zero_motor_state", "h"), ("zero_input", "p")]
)
def test_zero_substitutions_target_one_input(shapes, kind: str, key: str) -> None:
    sub = substitution(kind, shapes, V)
    assert list(sub) == [key] and sub[key].shape == shapes[key] and not sub[key].any()


def test_unknown_kind_rejected(shapes) -> None:
    with pytest.raises(InterventionError, match="depth_neg"):
        substitution("depth_zero", shapes, V)


@pytest.mark.parametrize("kind", KINDS)
def test_substituted_step_equals_counterfactual_on_substituted_input(ckpt, shapes, kind: str) -> None:
    tg = _warm(ckpt)
    p = _p(99)
    inputs = {"p": p, "depth": np.zeros(shapes["depth"], np.float32), "beta": tg.beta, "h": tg.h}
    inputs.update(substitution(kind, shapes, V))
    expected = tg.counterfactual(**inputs).a
    a, _ = tg.step(p, substitute=substitution(kind, shapes, V))
    assert np.array_equal(a, expected)


def test_default_depth_value_from_config() -> None:
    assert default_depth_value() == 0.5


# ------------------------------------------------------------------------------------------ schedule
def _run(schedule: InterventionSchedule, calls: int) -> list[str]:
    return [schedule.take_call().substitution for _ in range(calls)]


def test_schedule_next_call_only() -> None:
    s = InterventionSchedule()
    s.set_substitution("depth_neg", 1)
    assert _run(s, 3) == ["depth_neg", "", ""]


def test_schedule_n_calls() -> None:
    s = InterventionSchedule()
    s.set_substitution("zero_input", 3)
    assert _run(s, 5) == ["zero_input"] * 3 + ["", ""]


def test_schedule_until_cleared() -> None:
    s = InterventionSchedule()
    s.set_substitution("zero_upstream", -1)
    assert _run(s, 200) == ["zero_upstream"] * 200
    s.set_substitution("clear", 0)
    assert _run(s, 2) == ["", ""]


def test_schedule_replaces_substitution_and_keeps_reset_flag() -> None:
    s = InterventionSchedule()
    s.set_motor_state_reset(True)
    s.set_substitution("depth_pos", -1)
    s.set_substitution("depth_alt", 2)
    got = [s.take_call() for _ in range(3)]
    assert got == [Applied(True, "depth_alt"), Applied(True, "depth_alt"), Applied(True, "")]
    s.set_motor_state_reset(False)
    assert s.take_call() == Applied()


@pytest.mark.parametrize(
    ("kind", "calls", "text"),
    [
        ("bogus", 1, "unknown"),
        ("depth_neg", 0, "calls = 0 outside [1, 30000]"),
        ("depth_neg", -2, "calls = -2"),
    ],
)
def test_bad_request_lists_valid_and_changes_nothing(kind: str, calls: int, text: str) -> None:
    s = InterventionSchedule()
    s.set_substitution("zero_motor_state", 2)
    before = (s.kind, s.remaining, s.describe())
    with pytest.raises(InterventionError) as err:
        s.set_substitution(kind, calls)
    message = str(err.value)
    assert text in message
    if kind == "bogus":
        assert all(k in message for k in valid_kinds())
    else:
        assert "1 = next call only" in message and "-1 = until cleared" in message
    assert (s.kind, s.remaining, s.describe()) == before


def test_describe_says_what_is_in_force() -> None:
    s = InterventionSchedule()
    s.set_motor_state_reset(True)
    s.set_substitution("depth_neg", 4)
    assert s.describe() == "in force: motor_state_reset=on, substitution=depth_neg for the next 4 call(s)"


# --------------------------------------------------------------------------------------------- probe
def test_probe_leaves_rollout_untouched(ckpt) -> None:
    tg, twin = _warm(ckpt), _warm(ckpt)
    h, beta, n, last = tg.h, tg.beta, tg.n_calls, dict(tg.last_inputs)
    probe(tg, ProbeInputs.last_call(tg), V)
    assert np.array_equal(tg.h, h) and np.array_equal(tg.beta, beta) and tg.n_calls == n
    assert tg.pending == () and all(np.array_equal(tg.last_inputs[k], last[k]) for k in last)
    assert np.array_equal(tg.step(_p(7))[0], twin.step(_p(7))[0])


def test_probe_is_eq5(ckpt, shapes) -> None:
    tg = _warm(ckpt)
    xi = ProbeInputs.last_call(tg)
    deltas = probe(tg, xi, V)
    assert list(deltas) == list(KINDS) and all(np.isfinite(v) and v >= 0 for v in deltas.values())
    base = tg.counterfactual(p=xi.p, depth=xi.depth, beta=xi.beta, h=xi.h).a
    zero_p = tg.counterfactual(p=np.zeros(82), depth=xi.depth, beta=xi.beta, h=xi.h).a
    assert deltas["zero_input"] == pytest.approx(float(np.abs(zero_p - base).max()), abs=1e-6)
    assert deltas["zero_input"] > 0.0


def test_probe_delta_zero_for_identity_substitution(ckpt) -> None:
    tg = TGraph(ckpt)
    tg.step(np.zeros(82, np.float32))  # first call: p = 0, beta = 0, h = 0, depth = 0 are its inputs
    deltas = probe(tg, ProbeInputs.last_call(tg), V)
    assert deltas["zero_input"] == deltas["zero_upstream"] == deltas["zero_motor_state"] == 0.0


def test_probe_records_the_inputs_the_call_used(ckpt) -> None:
    tg = _warm(ckpt)
    with pytest.raises(ValueError, match="no policy call"):
        ProbeInputs.last_call(TGraph(ckpt))
    tg.reset_state_every_call = True
    tg.step(_p(11))
    xi = ProbeInputs.last_call(tg)
    assert not xi.h.any() and xi.beta.any() and np.array_equal(xi.p, _p(11))


# ------------------------------------------------------------------------------------ start / end
def test_tracker_n_call_substitution_ends_after_nth_call() -> None:
    tr, s = AppliedTracker(PERIOD), InterventionSchedule()
    changes = tr.on_call(10, 0.2, s.take_call(), s.upcoming())
    s.set_substitution("depth_neg", 2)
    changes += tr.on_request(s.upcoming())
    for step in (11, 12, 13):
        changes += tr.on_call(step, step * PERIOD, s.take_call(), s.upcoming())
    assert changes == [
        StateChange(11, 11 * PERIOD, Applied(False, "depth_neg")),
        StateChange(13, pytest.approx(13 * PERIOD), Applied()),
    ]


def test_tracker_clear_between_calls_ends_at_last_call_plus_one() -> None:
    tr, s = AppliedTracker(PERIOD), InterventionSchedule()
    s.set_motor_state_reset(True)
    assert tr.on_request(s.upcoming()) == []  # nothing acted yet
    changes = tr.on_call(5, 0.1, s.take_call(), s.upcoming()) + tr.on_call(
        6, 0.12, s.take_call(), s.upcoming()
    )
    s.set_motor_state_reset(False)
    changes += tr.on_request(s.upcoming())
    changes += tr.on_call(7, 0.14, s.take_call(), s.upcoming())
    assert changes == [StateChange(5, 0.1, Applied(True, "")), StateChange(7, pytest.approx(0.14), Applied())]


def test_tracker_withdrawn_before_any_call_reports_nothing() -> None:
    tr, s = AppliedTracker(PERIOD), InterventionSchedule()
    tr.on_call(0, 0.0, s.take_call(), s.upcoming())
    s.set_substitution("zero_input", -1)
    s.set_substitution("clear", 0)
    assert tr.on_request(s.upcoming()) == [] and tr.on_call(1, PERIOD, s.take_call(), s.upcoming()) == []


def test_transitions_end_old_and_start_new() -> None:
    assert transitions(Applied(True, "depth_pos"), Applied(True, "depth_alt")) == (
        ("depth_pos",),
        ("depth_alt",),
    )
    assert transitions(Applied(), Applied(True, "")) == ((), ("motor_state_reset",))
