"""The wheel works outside the repository: built with maturin, installed with pip into a fresh
venv in a temporary folder, its models and settings found inside the installed package, and
``python -m cassie_control run --duration 2 --estimator --log … --plot …`` run from there.

Slow (a release build, reusing scripts/setup's artifacts, and a pip install from the cache).
Run: .venv/bin/pytest tests/python/test_wheel.py -q
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BINDINGS = ROOT / "crates/pyo3-bindings"


def sh(*cmd, cwd, timeout=1800, env=None):
    p = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    assert p.returncode == 0, f"{cmd}: {p.returncode}\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, Path]:
    maturin = shutil.which("maturin", path=str(Path(sys.executable).parent)) or shutil.which("maturin")
    if maturin is None:
        pytest.skip("maturin is not installed (scripts/setup installs it)")
    work = tmp_path_factory.mktemp("wheel")
    dist = work / "dist"
    sh(maturin, "build", "--release", "--quiet", "--out", dist, cwd=BINDINGS)
    wheels = list(dist.glob("cassie_control-*.whl"))
    assert len(wheels) == 1, wheels
    venv = work / "venv"
    sh(sys.executable, "-m", "venv", venv, cwd=work)
    py = venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    sh(py, "-m", "pip", "install", "--quiet", wheels[0], cwd=work, env=env)
    return work, py


def test_wheel_holds_the_package_data(installed):
    import zipfile
    work, _ = installed
    names = set(zipfile.ZipFile(next((work / "dist").glob("*.whl"))).namelist())
    for f in ("models/cassie.urdf", "models/cassie.xml", "models/cassie.toml", "config/controller.toml",
              "config/estimator.toml", "config/robot.toml"):
        assert f"cassie_control/{f}" in names, f
    for f in (ROOT / "config").rglob("*.toml"):  # the joint maps too, whatever is shipped
        assert f"cassie_control/config/{f.relative_to(ROOT / 'config').as_posix()}" in names, f


def test_paths_resolve_inside_the_installed_package(installed):
    work, py = installed
    out = sh(py, "-c", "import cassie_control as c; print(c.model_path('mjcf')); print(c.model_path('urdf')); "
             "print(c.config_path('estimator.toml'))", cwd=work).stdout.split()
    site = (work / "venv").resolve()
    for p in out:
        assert Path(p).resolve().is_relative_to(site), p
        assert not Path(p).resolve().is_relative_to(ROOT), p
    assert Path(out[2]).read_text() == (ROOT / "config/estimator.toml").read_text()


def test_run_with_estimator_log_and_plot_from_outside_the_repo(installed):
    work, py = installed
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    p = sh(py, "-m", "cassie_control", "run", "--duration", "2", "--estimator", "--quiet",
           "--log", work / "run.mcap", "--plot", work / "run.png", cwd=work, env=env, timeout=900)
    result = json.loads(p.stdout.strip().splitlines()[-1])
    assert result["fell"] is False and result["duration"] == pytest.approx(2.0)
    assert "estimator:" in p.stderr
    assert (work / "run.mcap").stat().st_size > 100_000
    assert (work / "run.png").stat().st_size > 20_000
