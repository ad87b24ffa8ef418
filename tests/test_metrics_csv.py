"""``metrics.csv`` and ``train.log`` of a running run survive their file being replaced under it.

A tracked results directory meets ``git stash``/``git checkout`` while a run writes into it: git
replaces the file (a new inode), and a writer that kept its old handle would go on appending to an
unlinked file, losing every later row. Here the file is replaced by an older copy, or removed, or
cut short, between two appends: the next append writes it again, whole.
"""

from __future__ import annotations

import logging
import os
import shutil

import pytest

from macmarl.metrics import METRIC_COLUMNS, MetricsCSV, read_metrics
from macmarl.train import RunLog


def _row(t: int) -> dict[str, object]:
    return {**dict.fromkeys(METRIC_COLUMNS, ""), "timesteps": t, "eval/return_mean": t / 10}


def _timesteps(path) -> list[int]:
    return [int(r["timesteps"]) for r in read_metrics(path)]


def test_rows_append_to_the_history(tmp_path):
    path = tmp_path / "metrics.csv"
    metrics = MetricsCSV(path, [{k: str(v) for k, v in _row(1).items()}])
    metrics.append(_row(2))
    metrics.append(_row(3))
    metrics.close()
    assert _timesteps(path) == [1, 2, 3] and metrics.rows == 3


@pytest.mark.parametrize("how", ["replaced by an older copy", "removed", "cut short in place"])
def test_a_file_changed_under_the_run_is_written_again_whole(tmp_path, how):
    path = tmp_path / "metrics.csv"
    metrics = MetricsCSV(path)
    metrics.append(_row(1))
    older = tmp_path / "older.csv"
    shutil.copy(path, older)  # what git stash puts back: the committed version
    metrics.append(_row(2))
    if how == "replaced by an older copy":
        os.replace(older, path)
    elif how == "removed":
        path.unlink()
    else:
        with open(path, "r+") as f:
            f.truncate(os.path.getsize(older))
    metrics.append(_row(3))
    metrics.append(_row(4))
    metrics.close()
    assert _timesteps(path) == [1, 2, 3, 4] and metrics.rows == 4


def test_train_log_lines_follow_a_replaced_file(tmp_path):
    log = RunLog()
    log(tmp_path)
    logger = logging.getLogger("macmarl.test_metrics_csv")
    logger.setLevel(logging.INFO)
    try:
        logger.info("before")
        (tmp_path / "train.log").unlink()
        (tmp_path / "train.log").write_text("restored\n")
        logger.info("after")
    finally:
        log.close()
    lines = (tmp_path / "train.log").read_text().splitlines()
    assert lines[0] == "restored" and lines[-1].endswith("after")
