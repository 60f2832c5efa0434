"""Distillation smoke run (tiny core, config/train_smoke.yaml): the loss falls, resume is exact, the
constraints of the core hold after training, and the export loads as a checkpoint."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from fly_g1_policy.checkpoint import load_checkpoint
from fly_g1_policy.train.run import Trainer, TrainError
from fly_g1_policy.train.settings import beta_at
from fly_g1_sim.config import load_config
from fly_g1_sim.typed_config import load, replace

SMOKE = "train_smoke"


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Trainer:
    trainer = Trainer(SMOKE, tmp_path_factory.mktemp("full"))
    trainer.train(progress=False)
    return trainer


def test_loss_falls(uninterrupted: Trainer) -> None:
    losses = [r["loss"] for r in uninterrupted.state.log]
    assert len(losses) == 4
    assert losses[-1] < 0.5 * losses[0], losses


def test_resume_continues_exactly(uninterrupted: Trainer, tmp_path: Path) -> None:
    first = Trainer(SMOKE, tmp_path, iterations=2)
    first.train(progress=False)
    resumed = Trainer(SMOKE, tmp_path)
    assert resumed.resumed and resumed.state.iteration == 2
    resumed.train(progress=False)
    a, b = uninterrupted.model.state_dict(), resumed.model.state_dict()
    for key in a:
        assert torch.equal(a[key], b[key]), key
    assert [r["loss"] for r in resumed.state.log] == [r["loss"] for r in uninterrupted.state.log]
    assert resumed.state.samples_collected == uninterrupted.state.samples_collected


def test_constraints_hold_after_training(uninterrupted: Trainer) -> None:
    params = uninterrupted.model.to_params()
    init = uninterrupted.connectome
    assert np.all(params.w_mag >= 0.0)
    signs = np.sign(params.w_values()[params.w_values() != 0])
    assert np.all(signs == params.dale[params.src][params.w_values() != 0])
    assert params.nnz == init.nnz
    alpha = params.alpha()
    assert alpha.min() > params.alpha_lo and alpha.max() < params.alpha_hi


def test_export_is_a_checkpoint_with_training_provenance(uninterrupted: Trainer, tmp_path: Path) -> None:
    path = uninterrupted.export(tmp_path / "student.onnx")
    ckpt = load_checkpoint(path)
    training = ckpt.metadata["provenance"]["training"]
    assert training["iterations_run"] == 4
    assert training["teacher"]["sha256"] and training["samples_collected"] > 0
    assert (tmp_path / "student.provenance.json").is_file()


def test_export_last_writes_the_current_parameters(uninterrupted: Trainer, tmp_path: Path) -> None:
    path = uninterrupted.export(tmp_path / "last.onnx", "last")
    ckpt = load_checkpoint(path)
    assert ckpt.metadata["provenance"]["training"]["exported"] == {"which": "last", "iteration": 4}
    assert np.array_equal(ckpt.params.w_mag, uninterrupted.model.to_params().w_mag)
    with pytest.raises(ValueError, match="best or last"):
        uninterrupted.export(tmp_path / "x.onnx", "first")


def test_changed_config_refuses_to_resume(uninterrupted: Trainer, tmp_path: Path) -> None:
    cfg = load_config(SMOKE)
    cfg["learner"]["lr"] = 0.5
    import yaml

    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump(cfg))
    with pytest.raises(TrainError, match="another training config"):
        Trainer(str(other), Path(uninterrupted.out))


def test_beta_schedule_is_linear_then_constant() -> None:
    smoke = load(SMOKE)
    cfg = replace(smoke, mixing=replace(smoke.mixing, beta_start=1.0, beta_end=0.2, decay_iterations=4))
    assert [beta_at(cfg, i) for i in (0, 2, 4, 9)] == pytest.approx([1.0, 0.6, 0.2, 0.2])


def test_takeover_hands_control_to_the_teacher(uninterrupted: Trainer) -> None:
    from fly_g1_policy.train.rollout import EpisodeSpec, _init_worker, collect_episode

    _init_worker("reference")
    params = uninterrupted.model.to_params()

    def share(threshold: float) -> float:
        spec = EpisodeSpec("flat", 101, 0.5, 0.0, 0.0, 0.0, 1, 20, threshold, 5)
        return collect_episode(params, spec).student_share

    assert share(0.0) == 1.0  # no takeover: the student drives every call
    assert share(1e-9) == 0.0  # any deviation: the teacher drives every call


def test_phase_sync_keeps_the_teachers_clock_anti_phase_and_on_the_body() -> None:
    import math

    from fly_g1_policy.train.phase import resync
    from fly_g1_policy.train.rollout import _WORKER, _init_worker, _touchdown_phase
    from fly_g1_sim.episode import wrap_angle as wrap

    _init_worker("reference")
    td = _touchdown_phase()  # measured from teacher-only flat episodes
    assert td.shape == (2,) and np.all(np.isfinite(td))
    teacher = _WORKER["teacher"]
    teacher.reset()
    resync(teacher, td, (False, True))  # right foot touched down
    assert teacher.phase[1] == pytest.approx(td[1])
    assert abs(float(wrap(teacher.phase[0] - teacher.phase[1]))) == pytest.approx(math.pi, abs=1e-9)
    before = teacher.phase.copy()
    resync(teacher, td, (False, False))  # no touchdown: clock untouched
    assert np.array_equal(teacher.phase, before)


def test_r1_teacher_labels_on_stairs_with_phase_sync(tmp_path: Path) -> None:
    """A privileged R1 teacher (an untrained export: shapes suffice) labels a student rollout on stairs."""
    import yaml

    from fly_g1_policy.rl.run import RLTrainer

    r1 = RLTrainer("rl_smoke", tmp_path / "r1").export(tmp_path / "r1.onnx")
    cfg = load_config(SMOKE)
    cfg.update(teacher="r1", teacher_checkpoint=str(r1), iterations=1)
    cfg["rollout"].update(terrains={"upstairs": 1.0}, phase_sync=True)
    path = tmp_path / "train_r1_smoke.yaml"
    path.write_text(yaml.safe_dump(cfg))
    trainer = Trainer(str(path), tmp_path / "run")
    trainer.train(progress=False)
    assert trainer.state.samples_collected > 0
    ident = trainer.provenance(0)["teacher"]
    assert ident["kind"] == "r1" and ident["file"] == "r1.onnx" and len(ident["sha256"]) == 64


def test_evaluation_condition_may_name_a_random_terrains_seed(uninterrupted: Trainer) -> None:
    """[terrain, speed, yaw] runs the evaluation instance; a fourth entry names another seed."""
    from fly_g1_policy.train import rollout
    from fly_g1_sim.terrain import make_terrain

    rollout._init_worker("hold")
    params = uninterrupted.model.to_params()
    default = rollout.evaluate_condition(params, ("rough", 0.5, 0.025))
    other = rollout.evaluate_condition(params, ("rough", 0.5, 0.025, 6001))
    assert default["seed"] == make_terrain("rough").seed != 6001
    assert other["seed"] == 6001 and other["yaw"] == 0.025


def test_snapshot_every_exports_the_current_parameters(tmp_path: Path) -> None:
    import yaml

    cfg = load_config(SMOKE)
    cfg.update(snapshot_every=2, iterations=2)
    path = tmp_path / "snap.yaml"
    path.write_text(yaml.safe_dump(cfg))
    trainer = Trainer(str(path), tmp_path / "run")
    trainer.train(progress=False)
    snap = tmp_path / "run" / "snapshots" / "it_0002.onnx"
    ckpt = load_checkpoint(snap)
    assert ckpt.metadata["provenance"]["training"]["exported"] == {"which": "last", "iteration": 2}
    assert np.array_equal(ckpt.params.w_mag, trainer.model.to_params().w_mag)
    assert sorted(p.name for p in snap.parent.glob("*.onnx")) == ["it_0002.onnx"]
    assert (snap.parent / "it_0002.provenance.json").is_file()
