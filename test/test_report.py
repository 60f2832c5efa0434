"""The HTML/Markdown report: paper values side by side, embedded figures, provenance; CLI entry points."""

from __future__ import annotations

import re

import pytest

from fly_g1_study import pipeline, summary
from fly_g1_study.main import main
from test_support import study_fixture as sf


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = sf.build_study(tmp_path_factory.mktemp("study") / "study")
    out = root.parent / "report"
    result, html_path, md_path = pipeline.report([root], out, images=False)
    return result, html_path.read_text(), md_path.read_text()


def test_html_is_self_contained(built):
    _, html, _ = built
    srcs = re.findall(r'src="([^"]*)"', html)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "<link" not in html and "http" not in html.split("<h2>Provenance")[0]


def test_every_macro_next_to_the_paper_value(built):
    _, html, md = built
    paper = summary.paper_values().macros
    for name in summary.MACROS:
        row = re.search(rf"<tr><td>{name}</td><td>([^<]*)</td><td>([^<]*)</td></tr>", html)
        assert row, name
        assert row.group(2).replace(",", "") in (str(paper[name]), f"{paper[name]:.3f}")
        assert f"| {name} |" in md


def test_condition_table_in_paper_format(built):
    _, html, _ = built
    assert "<td>Flat</td><td>0.5</td><td>2/2</td><td>5.40</td>" in html
    assert "3/3 | 6.85 | 0.120 | 3/3" in html  # the paper's flat 0.5 row


def test_figures_and_checkpoint_sections(built):
    result, html, md = built
    n_png = sum(1 for v in result.figures.values() if not isinstance(v, str))
    assert html.count("<figure") == n_png >= 7
    assert "float64 vs ONNX Runtime" in html and "recurrent core states" in html
    assert "![All planned condition outcomes](figures/outcomes.png)" in md
    assert "commit" in html and "synthetic" in html


def test_analyze_cli_writes_tables(tmp_path):
    root = sf.build_study(tmp_path / "study")
    assert main(["analyze", str(root), "--out", str(tmp_path / "a"), "--no-images"]) == 0
    assert (tmp_path / "a" / "summary.json").is_file() and (
        tmp_path / "a" / "figures" / "outcomes.png"
    ).is_file()


def test_cli_bad_input_is_an_error_not_a_crash(tmp_path, capsys):
    assert main(["report", str(tmp_path / "missing")]) == 1
    assert "does not exist" in capsys.readouterr().err


def test_report_in_headless_browser(built, tmp_path):
    import subprocess

    from test_support.requires import require_browser

    browser = require_browser()  # skipped without Chromium, failed under CI=true

    page = tmp_path / "report.html"
    page.write_text(built[1])
    shot = tmp_path / "shot.png"
    subprocess.run(
        [
            browser,
            "--headless",
            "--no-sandbox",  # the sandbox refuses to run as root (CI here)
            "--disable-gpu",
            f"--screenshot={shot}",
            "--window-size=1200,3000",
            page.as_uri(),
        ],
        check=True,
        timeout=120,
        capture_output=True,
    )
    import numpy as np
    from PIL import Image

    with Image.open(shot) as im:
        rgb = np.asarray(im.convert("RGB"), dtype=np.int16)
    assert rgb.shape[:2] == (3000, 1200)
    ink = (rgb.min(axis=2) < 128).mean()  # table text, rules and plot lines
    saturated = ((rgb.max(axis=2) - rgb.min(axis=2)) > 80).mean()  # heat-map and plot colours
    assert ink > 0.01, f"almost nothing drawn ({ink:.4f} of the page dark)"
    assert saturated > 0.02, f"no figure rendered ({saturated:.4f} of the page coloured)"
    top = rgb[:600]  # the terrain-speed table comes first: dark text on white, no figure colours yet
    assert (top.min(axis=2) < 128).mean() > 0.01 and ((top.max(axis=2) - top.min(axis=2)) > 80).mean() < 0.01


def test_the_report_names_no_absolute_path(tmp_path) -> None:
    from fly_g1_study.report import _shown_path
    from fly_g1_study.summary import paper_values

    assert not paper_values().source.startswith("/")
    assert _shown_path(tmp_path / "study") == "study"
