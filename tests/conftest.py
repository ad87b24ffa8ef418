"""Tests marked ``cuda`` run on ``MACMARL_TEST_DEVICE`` (default ``cuda``): skipped where torch sees no
CUDA device, a failure instead with ``MACMARL_REQUIRE_CUDA=1`` (the GPU check's setting, so that a
broken CUDA install cannot pass as skips). ``benchmarks/gpu_check.sh --cpu`` runs them on the CPU."""

from __future__ import annotations

import os

import pytest


def test_device() -> str:
    """The device the ``cuda``-marked tests train on."""
    return os.environ.get("MACMARL_TEST_DEVICE", "cuda")


test_device.__test__ = False  # a helper, not a test


def pytest_runtest_setup(item: pytest.Item) -> None:
    if item.get_closest_marker("cuda") is None or test_device() != "cuda":
        return
    import torch

    if not torch.cuda.is_available():
        why = f"torch {torch.__version__} (CUDA {torch.version.cuda}) sees no CUDA device"
        if os.environ.get("MACMARL_REQUIRE_CUDA") == "1":
            pytest.fail(f"MACMARL_REQUIRE_CUDA=1, but {why}", pytrace=False)
        pytest.skip(why)
