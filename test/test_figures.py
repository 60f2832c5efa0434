"""Figures of a study (PNG files) and headless renders of recorded states."""

from __future__ import annotations

import numpy as np
import pytest

from fly_g1_study import analysis, figures
from test_support import study_fixture as sf

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return analysis.load([sf.build_study(tmp_path_factory.mktemp("study") / "study")])


@pytest.fixture(scope="module")
def connectome():
    from fly_g1_policy.connectome import build_connectome

    return build_connectome()


def _is_png(path) -> bool:
    return path.is_file() and path.read_bytes()[:8] == PNG and path.stat().st_size > 5000


@pytest.mark.parametrize(
    "fn",
    [
        figures.outcomes_heatmap,
        figures.interventions,
        figures.forward_traces,
        figures.trajectories,
        figures.core_activity,
    ],
)
def test_study_figure_is_a_png(data, tmp_path, fn):
    assert _is_png(fn(data, tmp_path))


def test_connectome_figures_are_pngs(connectome, tmp_path):
    assert _is_png(figures.connectivity(connectome, tmp_path))
    assert _is_png(figures.core_size(connectome, {"states": connectome.n, "nnz_W": connectome.nnz}, tmp_path))


def test_missing_run_skips_with_reason(tmp_path):
    empty = analysis.StudyData("study", tmp_path, [])
    with pytest.raises(figures.FigureSkippedError, match="no runs"):
        figures.outcomes_heatmap(empty, tmp_path)
    with pytest.raises(figures.FigureSkippedError, match="rough"):
        figures.core_activity(empty, tmp_path)


def test_all_figures_reports_skips_instead_of_failing(tmp_path):
    empty = analysis.StudyData("study", tmp_path, [])
    out = figures.all_figures(empty, tmp_path, images=False)
    assert all(isinstance(v, str) and v.startswith("skipped") for v in out.values())


def _render():
    from test_support.requires import require_gl

    return require_gl()  # skipped without OpenGL, failed under CI=true


def test_rendered_frame_shows_the_recorded_state():
    render = _render()
    arr = sf.episode_arrays(0.5, 100)
    frames = render.render_times("flat", arr, [0.0, 2.0], "flat", 0.5)
    a, b = frames[0].image, frames[1].image
    assert a.shape == b.shape and a.dtype == np.uint8 and a.std() > 5
    assert frames[1].position[0] == pytest.approx(arr["base_pos"][100, 0])
    assert "t = 2.00 s" in frames[1].caption and "x = 0.90 m" in frames[1].caption
    arr2 = dict(arr, q=arr["q"] + 0.6)  # another pose at the same time and place renders differently
    c = render.render_times("flat", arr2, [2.0])[0].image
    assert np.abs(c.astype(int) - b.astype(int)).sum() > 0


def test_gif_video_has_one_frame_per_sample(tmp_path):
    render = _render()
    from PIL import Image

    arr = sf.episode_arrays(0.5, 10)  # 0.2 s at 25 fps: 6 frames
    out = render.render_video("flat", arr, tmp_path / "ep.gif", 0.5, progress=False)
    with Image.open(out) as im:
        assert im.n_frames == 6


def test_unavailable_video_format_is_a_clear_error(tmp_path):
    from fly_g1_study import render

    with pytest.raises(render.RenderUnavailableError, match="unknown video format"):
        render.video_writer(tmp_path / "x.avi")
    try:
        import av  # noqa: F401
    except ImportError:
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            with pytest.raises(render.RenderUnavailableError, match="MP4 needs"):
                render.video_writer(tmp_path / "x.mp4")


@pytest.mark.parametrize("name", ["ABSOLUTE/elsewhere/x", "../x", "..", "a/../../b"])
def test_render_of_a_bag_writes_under_the_working_folder_whatever_its_metadata_names(
    tmp_path, monkeypatch, name
):
    from fly_g1_study.main import main
    from test_support.episode_bag import write_episode_bag

    _render()
    work = tmp_path / "work"
    (tmp_path / "elsewhere").mkdir()
    work.mkdir()
    controller = name.replace("ABSOLUTE", str(tmp_path))
    write_episode_bag(work / "bag", 10, controller=controller)
    monkeypatch.chdir(work)
    assert main(["render", "bag"]) == 0
    written = sorted(tmp_path.rglob("*.png"))
    assert len(written) == 1 and written[0].parent == work
    assert "/" not in written[0].name and not written[0].name.startswith(".")


def test_safe_basename_keeps_plain_run_ids_and_drops_every_path_part():
    from fly_g1_study.render import safe_basename

    assert safe_basename("t_graph-intact-flat-0.5-+0.00") == "t_graph-intact-flat-0.5-+0.00"
    assert safe_basename("/etc/passwd") == "_etc_passwd"
    assert safe_basename("..") == "episode" and safe_basename("../x") == "_x"
    assert safe_basename("a\\b\x00c") == "a_b_c"
