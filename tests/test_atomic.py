"""The one atomic writer: a failed write leaves the old file, a finished one replaces it whole."""

import json

import pytest

from macmarl.atomic import atomic_open, atomic_write, atomic_write_json


def test_a_write_replaces_the_file_whole(tmp_path):
    path = tmp_path / "sub" / "status.json"
    atomic_write_json(path, {"a": 1})
    atomic_write(path, b'{"b": 2}')
    assert json.loads(path.read_text()) == {"b": 2}
    assert [p.name for p in path.parent.iterdir()] == ["status.json"]  # no temporary file left


def test_a_failed_write_leaves_the_old_file(tmp_path):
    path = tmp_path / "best.pt"
    atomic_write(path, "old")
    with pytest.raises(RuntimeError):
        with atomic_open(path, "w") as fh:
            fh.write("half")
            raise RuntimeError("crash mid-write")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["best.pt"]


def test_a_writer_function_and_an_append_mode_refusal(tmp_path):
    atomic_write(tmp_path / "x.bin", lambda fh: fh.write(b"\x00\x01"))
    assert (tmp_path / "x.bin").read_bytes() == b"\x00\x01"
    with pytest.raises(ValueError, match="mode must be"):
        with atomic_open(tmp_path / "x.bin", "a"):
            pass
