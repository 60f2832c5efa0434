"""fly-g1 render --atlas: one picture per terrain from the recorded states at the atlas speed and time."""

from __future__ import annotations

import numpy as np
import pytest

from fly_g1_study import analysis
from test_support import study_fixture as sf

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return sf.build_study(tmp_path_factory.mktemp("study") / "study")


@pytest.fixture(scope="module")
def rendered(study):
    from fly_g1_study.atlas import atlas_frames
    from test_support.requires import require_gl

    require_gl()  # skipped without OpenGL, failed under CI=true
    return atlas_frames(analysis.load([study]))


def test_atlas_settings_are_the_studys():
    from fly_g1_study.atlas import atlas_settings

    assert atlas_settings() == (0.5, 4.0)


def test_one_frame_per_recorded_terrain_in_config_order(rendered):
    from fly_g1_sim.terrain import terrain_names

    frames, missing = rendered
    present = [t for t in terrain_names() if t in sf.TERRAINS]
    assert len(frames) == len(present)
    assert sorted(missing) == sorted(set(terrain_names()) - set(sf.TERRAINS))
    assert [f.caption.split(" | ")[0] for f in frames] == [analysis_display(t) for t in present]


def analysis_display(terrain: str) -> str:
    from fly_g1_study.figures import _display

    return _display(terrain)


def test_frames_show_the_recorded_state_at_4_s(rendered):
    frames, _ = rendered
    arr = sf.episode_arrays(0.5, sf.CALLS)
    k = int(np.argmin(np.abs(arr["time"] - 4.0)))
    for f in frames:
        assert f.time == pytest.approx(4.0)
        np.testing.assert_allclose(f.position, arr["base_pos"][k])
        assert f.image.std() > 5  # not a blank picture


def test_render_atlas_cli_writes_a_png(study, tmp_path, rendered):
    from fly_g1_study.main import main

    out = tmp_path / "atlas.png"
    assert main(["render", str(study), "--atlas", "--out", str(out)]) == 0
    assert out.is_file() and out.read_bytes()[:8] == PNG and out.stat().st_size > 5000
