"""The one reader of a study's JSON-lines records: torn last lines set aside, bad lines named."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fly_g1_study.records import RecordError, append_jsonl, read_jsonl, resume_rows

ROWS = [{"run_id": f"r{k}", "steps": k} for k in range(3)]


def _write(path: Path, rows: list[dict], tail: bytes = b"") -> bytes:
    data = b"".join(json.dumps(r, sort_keys=True).encode() + b"\n" for r in rows) + tail
    path.write_bytes(data)
    return data


def test_a_torn_last_line_is_left_out_and_the_file_kept_when_reading(tmp_path: Path, capsys) -> None:
    path = tmp_path / "results.jsonl"
    data = _write(path, ROWS[:2], b'{"run_id": "r2", "st')
    assert read_jsonl(path) == ROWS[:2]
    assert path.read_bytes() == data  # a reader changes nothing
    assert "torn last line 3" in capsys.readouterr().err


def test_repair_moves_a_torn_last_line_aside_and_cuts_it(tmp_path: Path, capsys) -> None:
    path = tmp_path / "results.jsonl"
    _write(path, ROWS[:2], b'{"run_id": "r2", "st')
    assert read_jsonl(path, repair=True) == ROWS[:2]
    assert (tmp_path / "results.jsonl.torn").read_bytes() == b'{"run_id": "r2", "st\n'
    assert "results.jsonl.torn" in capsys.readouterr().err
    append_jsonl(path, ROWS[2])
    assert read_jsonl(path) == ROWS  # the next row is a line of its own


def test_a_bad_line_before_the_last_is_an_error_naming_it_and_nothing_changes(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    data = _write(path, ROWS[:1], b'{"run_id": "r1", "st\n' + json.dumps(ROWS[2]).encode() + b"\n")
    for repair in (False, True):
        with pytest.raises(RecordError, match=r"results.jsonl: line 2 is not JSON"):
            read_jsonl(path, repair=repair)
    assert path.read_bytes() == data and not (tmp_path / "results.jsonl.torn").exists()


def test_a_terminated_bad_last_line_is_an_error_not_a_torn_line(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    _write(path, ROWS[:2], b"garbage\n")
    with pytest.raises(RecordError, match="line 3 is not JSON"):
        read_jsonl(path, repair=True)


def test_a_complete_row_without_its_newline_is_kept_and_terminated(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    _write(path, ROWS[:1], json.dumps(ROWS[1], sort_keys=True).encode())
    assert read_jsonl(path, repair=True) == ROWS[:2]
    assert path.read_bytes().endswith(b"}\n")


def test_append_after_an_unrepaired_torn_line_keeps_the_new_row(tmp_path: Path) -> None:
    path = tmp_path / "probes.jsonl"
    _write(path, ROWS[:1], b'{"run_id": "r1"')
    append_jsonl(path, ROWS[2])
    with pytest.raises(RecordError, match="line 2 is not JSON"):  # the fragment: now a named bad line
        read_jsonl(path)
    assert path.read_text().splitlines()[2] == json.dumps(ROWS[2], sort_keys=True)


def test_rows_that_are_not_objects_or_lack_run_id_are_named(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    path.write_text("[1, 2]\n")
    with pytest.raises(RecordError, match="line 1 is not a JSON object"):
        read_jsonl(path)
    path.write_text('{"run_id": "a"}\n{"steps": 3}\n')
    with pytest.raises(RecordError, match=r"line 2 lacks \['run_id'\]"):
        resume_rows(tmp_path)


def test_resume_sets_aside_torn_lines_of_results_and_probes(tmp_path: Path) -> None:
    _write(tmp_path / "results.jsonl", ROWS[:1], b'{"run_')
    _write(tmp_path / "probes.jsonl", ROWS[:2], b'{"run_id": "r2", "de')
    assert resume_rows(tmp_path) == ROWS[:1]
    assert read_jsonl(tmp_path / "probes.jsonl") == ROWS[:2]
    assert (tmp_path / "results.jsonl.torn").read_text() == '{"run_\n'
    assert (tmp_path / "probes.jsonl.torn").read_text() == '{"run_id": "r2", "de\n'


def test_the_digest_reads_through_the_same_reader(tmp_path: Path) -> None:
    from fly_g1_study.digest import digest_lines

    path = tmp_path / "results.jsonl"
    _write(path, ROWS)
    whole = digest_lines(path)
    _write(tmp_path / "two.jsonl", ROWS[:2])
    _write(path, ROWS[:2], b'{"run_id": "r2", "st')
    assert digest_lines(path) == digest_lines(tmp_path / "two.jsonl")  # the torn line left out
    assert digest_lines(path) != whole
    _write(path, ROWS[:1], b"{bad\n" + json.dumps(ROWS[2]).encode() + b"\n")
    with pytest.raises(RecordError, match="line 2"):
        digest_lines(path)
