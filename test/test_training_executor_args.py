"""The trainers' ``--executor`` / ``--address`` options (fly_g1_sim.executor_args): local by default, an
unknown executor or an address without Ray is refused with a clear message before anything runs."""

from __future__ import annotations

import pytest

from fly_g1_policy.rl.__main__ import build_parser as rl_parser
from fly_g1_policy.rl.__main__ import main as rl_main
from fly_g1_policy.train.__main__ import build_parser as distil_parser
from fly_g1_policy.train.__main__ import main as distil_main

MAINS = {"train": distil_main, "rl": rl_main}


@pytest.mark.parametrize("parser", [distil_parser, rl_parser], ids=["train", "rl"])
def test_the_executor_is_local_without_an_address_by_default(parser) -> None:
    args = parser().parse_args([])
    assert (args.executor, args.address) == ("local", "")
    args = parser().parse_args(["--executor", "ray", "--address", "127.0.0.1:6390"])
    assert (args.executor, args.address) == ("ray", "127.0.0.1:6390")


@pytest.mark.parametrize("name", sorted(MAINS))
def test_an_unknown_executor_is_refused(name, capsys, tmp_path) -> None:
    with pytest.raises(SystemExit) as exc:
        MAINS[name](["--out", str(tmp_path), "--executor", "dask"])
    assert exc.value.code == 2
    assert "argument --executor: invalid choice: 'dask' (choose from" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("name", sorted(MAINS))
def test_an_address_needs_the_ray_executor(name, capsys, tmp_path) -> None:
    with pytest.raises(SystemExit) as exc:
        MAINS[name](["--out", str(tmp_path), "--address", "127.0.0.1:6390"])
    assert exc.value.code == 2
    assert "error: --address needs --executor ray" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_the_pools_refuse_an_unknown_executor_or_an_address_without_ray() -> None:
    from fly_g1_policy.rl.run import open_pool as rl_pool
    from fly_g1_policy.schemas import RLConfig, TrainConfig
    from fly_g1_policy.train.run import open_pool as distil_pool
    from fly_g1_sim.typed_config import load

    for open_pool, cfg in (
        (distil_pool, load("train_smoke", TrainConfig)),
        (rl_pool, load("rl_smoke", RLConfig)),
    ):
        with pytest.raises(ValueError, match="unknown executor 'dask'"):
            open_pool(cfg, "dask")
        with pytest.raises(ValueError, match="needs the ray executor"):
            open_pool(cfg, "local", "127.0.0.1:6390")
