"""macmarl as an installed package: the wheel carries every config, and the app composes them
from any directory when macmarl is installed from that wheel (not the checkout), a user's own
config folder included (``hydra.searchpath``).

The wheel is installed with ``--no-deps`` into a fresh venv whose dependencies come from this
interpreter's site-packages (a ``.pth`` line), so the test runs offline and fast. CI's
``.ci/run`` does the full check: a fresh venv from the registries, training, a sweep and the zoo.
"""

from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytest.importorskip("setuptools", reason="building the wheel offline needs setuptools in this venv")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel, built from a copy of what it is made of (the build writes ``build/`` and
    ``*.egg-info`` beside its sources: not into the checkout that other tests import from)."""
    tree = tmp_path_factory.mktemp("tree")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, tree / name)
    skip = shutil.ignore_patterns("__pycache__", "*.egg-info")
    for name in ("src", "conf"):  # src/macmarl/conf links to ../../conf: the copy keeps the link
        shutil.copytree(ROOT / name, tree / name, symlinks=True, ignore=skip)
    out = tmp_path_factory.mktemp("wheel")
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                            "-w", str(out), str(tree)], capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr[-2000:]
    (path,) = out.glob("macmarl-*.whl")
    return path


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> Path:
    """A fresh venv holding the wheel; torch, hydra ... from this interpreter's site-packages only
    (a ``.pth`` line adds a folder to sys.path without reading the editable install's own ``.pth``)."""
    root = tmp_path_factory.mktemp("venv") / "wv"
    subprocess.run([sys._base_executable, "-m", "venv", "--without-pip", str(root)], check=True, timeout=300)
    python = root / "bin" / "python"
    purelib = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             capture_output=True, text=True, check=True).stdout.strip()
    Path(purelib, "macmarl_test_deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    install = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q",
                              str(wheel)], capture_output=True, text=True, timeout=600)
    assert install.returncode == 0, install.stderr[-2000:]
    return root


def _run(venv: Path, argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["WANDB_MODE"] = "disabled"
    return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


def test_the_wheel_holds_every_config(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    configs = {p.relative_to(ROOT / "conf").as_posix() for p in (ROOT / "conf").rglob("*.yaml")}
    assert len(configs) > 50
    missing = sorted(c for c in configs if f"macmarl/conf/{c}" not in names)
    assert not missing, f"configs missing from the wheel: {missing}"
    assert "macmarl/conf/__init__.py" in names and "hydra_plugins/macmarl_launchers/__init__.py" in names
    assert any(n.startswith("macmarl/zoo/data/") and n.endswith(".pt") for n in names)


def test_the_installed_app_composes_from_another_directory(venv, tmp_path):
    where = _run(venv, [str(venv / "bin" / "python"), "-c", "import macmarl.conf; print(macmarl.conf.__file__)"],
                 tmp_path)
    assert where.returncode == 0, where.stderr[-2000:]
    assert where.stdout.strip().startswith(str(venv)), where.stdout  # the wheel's copy, not the checkout
    out = _run(venv, [str(venv / "bin" / "macmarl-train"), "experiment=smoke", "env=bp8", "--cfg", "job"], tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "name: bp8" in out.stdout and "total_timesteps: 2000" in out.stdout
    bad = _run(venv, [str(venv / "bin" / "macmarl-train"), "env=bp7"], tmp_path)
    assert bad.returncode == 1 and bad.stderr.strip().count("\n") == 0 and "bp6" in bad.stderr
    assert not any(tmp_path.iterdir())  # composing writes nothing; the refusal neither


def test_a_users_config_folder_joins_through_hydra_searchpath(venv, tmp_path):
    mine = tmp_path / "my_conf" / "experiment"
    mine.mkdir(parents=True)
    (mine / "tiny_bp8.yaml").write_text(
        "# @package _global_\ndefaults:\n  - /experiment/smoke\n  - override /env: bp8\n  - _self_\n"
        "total_timesteps: 1000\n")
    out = _run(venv, [str(venv / "bin" / "macmarl-train"), f"hydra.searchpath=[file://{tmp_path / 'my_conf'}]",
                      "experiment=tiny_bp8", "--cfg", "job"], tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "name: bp8" in out.stdout and "total_timesteps: 1000" in out.stdout
    without = _run(venv, [str(venv / "bin" / "macmarl-train"), "experiment=tiny_bp8"], tmp_path)
    assert without.returncode == 1
    assert "experiment=tiny_bp8: no such experiment config; choose one of" in without.stderr


def test_the_installed_sweep_command_answers_help_and_list(venv, tmp_path):
    for flag in ("--help", "--list"):
        out = _run(venv, [str(venv / "bin" / "macmarl-reproduce"), flag], tmp_path)
        assert out.returncode == 0 and out.stdout.strip(), (flag, out.stderr[-2000:])
    assert not any(tmp_path.iterdir())
