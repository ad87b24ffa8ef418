"""Where and in which precision the learner computes: ``train.device`` and ``train.precision``.

``device``: ``cpu``, ``cuda`` or ``auto`` (cuda when available). Collection always runs on
the CPU; only the learner and its batch move. ``precision``: ``fp32``, or ``bf16`` autocast
of the critic passes (their backward follows; the actors stay float32, see
``ActorCriticLearner.log_probs``), refused at start-up where the device has no bf16
arithmetic, so that the setting never silently does nothing. Weights, Adam, PopArt
statistics, returns and GAE are float32/float64 in both. Also here: what ``train.deterministic``
needs on each device, and the CUDA generator states a checkpoint carries.
"""

from __future__ import annotations

import contextlib
import os

import torch

from macmarl.config import DEVICES, PRECISIONS


def resolve_device(name: str) -> torch.device:
    """``train.device`` -> a torch device; ``cuda`` without a usable GPU is an error."""
    if name not in DEVICES:
        raise ValueError(f"train.device must be one of {DEVICES}, got {name!r}")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("train.device=cuda, but this torch sees no CUDA device "
                         f"(torch {torch.__version__}, built with CUDA {torch.version.cuda}); use cpu or auto")
    return torch.device(name)


def bf16_support(device: torch.device) -> tuple[bool, str]:
    """Whether ``device`` has bf16 matrix arithmetic, and what was found."""
    if device.type == "cuda":
        ok = torch.cuda.is_bf16_supported()
        return ok, f"{torch.cuda.get_device_name(device)}: bf16 {'supported' if ok else 'not supported'}"
    if device.type == "cpu":
        units = [name for name, has in (("AVX512-BF16", torch.cpu._is_avx512_bf16_supported()),
                                        ("AMX", torch.cpu._is_amx_tile_supported())) if has]
        ok = bool(units) and torch.backends.mkldnn.is_available()
        return ok, ("CPU bf16 units: " + "+".join(units)) if ok else "this CPU has no AVX512-BF16 or AMX units"
    return False, f"bf16 autocast is not set up for device type {device.type!r}"


def check_precision(precision: str, device: torch.device) -> None:
    if precision not in PRECISIONS:
        raise ValueError(f"train.precision must be one of {PRECISIONS}, got {precision!r}")
    if precision == "bf16":
        ok, why = bf16_support(device)
        if not ok:
            raise ValueError(f"train.precision=bf16 needs bf16 arithmetic on {device}: {why}; use train.precision=fp32")


def autocast(precision: str, device: torch.device) -> contextlib.AbstractContextManager:
    """The context of a learner forward pass: bf16 autocast, or nothing for fp32."""
    if precision == "bf16":
        return torch.autocast(device.type, dtype=torch.bfloat16)
    return contextlib.nullcontext()


# CUBLAS_WORKSPACE_CONFIG values with which cuBLAS is deterministic (CUDA docs, "Results reproducibility").
CUBLAS_DETERMINISTIC = (":4096:8", ":16:8")


def use_deterministic_algorithms(device: torch.device) -> None:
    """``train.deterministic=true``: torch's deterministic algorithms and, on CUDA, the cuBLAS
    workspace setting they require (``CUBLAS_WORKSPACE_CONFIG=:4096:8`` unless already set to a
    deterministic value; it must precede the process's first cuBLAS call), else refused by name."""
    if device.type == "cuda":
        value = os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", CUBLAS_DETERMINISTIC[0])
        if value not in CUBLAS_DETERMINISTIC:
            raise ValueError(f"train.deterministic=true on CUDA needs CUBLAS_WORKSPACE_CONFIG set to one of "
                             f"{CUBLAS_DETERMINISTIC}, but the environment sets {value!r}; unset it or fix it")
        torch.backends.cudnn.benchmark = False
    torch.use_deterministic_algorithms(True)


def cuda_rng_states() -> list[torch.Tensor]:
    """The state of every CUDA generator (uint8 CPU tensors) once this process has used CUDA, else ``[]``."""
    if not (torch.cuda.is_available() and torch.cuda.is_initialized()):
        return []
    return [state.cpu() for state in torch.cuda.get_rng_state_all()]


def set_cuda_rng_states(states: list[torch.Tensor]) -> None:
    """Restore :func:`cuda_rng_states` (those of the devices this machine has; nothing without CUDA)."""
    if states and torch.cuda.is_available():
        for index, state in enumerate(states[:torch.cuda.device_count()]):
            torch.cuda.set_rng_state(state, index)
