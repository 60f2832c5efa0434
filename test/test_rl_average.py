"""Weight averaging of R1 run states (fly_g1_policy.rl.average)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from fly_g1_policy.rl.average import AverageError, average_actors, average_states, main


def _actor(residual: float, base: float = 1.0) -> dict[str, torch.Tensor]:
    return {
        "base.head.weight": torch.full((2, 3), base),
        "mlp.0.weight": torch.full((4, 3), residual),
        "mlp.0.bias": torch.arange(4, dtype=torch.float32) * residual,
    }


def _state(path: Path, residual: float, iteration: int, digest: str = "d", base: float = 1.0) -> Path:
    torch.save(
        {"digest": digest, "actor": _actor(residual, base), "critic": {"w": torch.tensor([float(iteration)])},
         "iteration": iteration, "residual_base": {"checkpoint": "r1.onnx"}, "lineage": [{"run": 9}]},
        path,
    )  # fmt: skip
    return path


def test_the_residual_is_the_mean_of_the_inputs() -> None:
    out = average_actors([_actor(1.0), _actor(2.0), _actor(6.0)])
    assert torch.equal(out["mlp.0.weight"], torch.full((4, 3), 3.0))
    assert torch.equal(out["mlp.0.bias"], torch.arange(4, dtype=torch.float32) * 3.0)
    assert torch.equal(out["base.head.weight"], torch.full((2, 3), 1.0))


def test_a_changed_frozen_base_is_refused() -> None:
    with pytest.raises(AverageError, match="frozen base"):
        average_actors([_actor(1.0), _actor(1.0, base=2.0)])


def test_states_of_another_config_are_refused(tmp_path: Path) -> None:
    a = _state(tmp_path / "a.pt", 1.0, 10)
    b = _state(tmp_path / "b.pt", 2.0, 20, digest="other")
    with pytest.raises(AverageError, match="different configs"):
        average_states([a, b])


def test_the_state_keeps_the_last_input_and_names_every_input(tmp_path: Path) -> None:
    a = _state(tmp_path / "a.pt", 1.0, 10)
    b = _state(tmp_path / "b.pt", 3.0, 20)
    out = tmp_path / "avg.pt"
    assert main(["--out", str(out), str(a), str(b)]) == 0
    s = torch.load(out, weights_only=False)
    assert torch.equal(s["actor"]["mlp.0.weight"], torch.full((4, 3), 2.0))
    assert s["iteration"] == 20 and torch.equal(s["critic"]["w"], torch.tensor([20.0]))
    assert s["lineage"][0] == {"run": 9}
    assert [e["iteration"] for e in s["lineage"][-1]["averaged"]] == [10, 20]


def test_a_missing_input_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--out", str(tmp_path / "avg.pt"), str(tmp_path / "nope.pt")]) == 2
    assert "no such state file" in capsys.readouterr().err
