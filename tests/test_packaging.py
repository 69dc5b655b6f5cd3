"""The wheel carries device_models/ and circuits/, and the package finds them there; CI runs
the README's test command."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile

import pytest

from xbar.resources import circuits_dir, device_models_dir


def test_checkout_finds_the_data_folders(repo_root):
    shipped = (repo_root / "device_models", repo_root / "xbar" / "device_models")
    assert device_models_dir() in shipped
    assert (device_models_dir() / "sno_gas.toml").is_file()
    assert circuits_dir().is_dir()


@pytest.mark.slow
def test_wheel_ships_the_cards_and_finds_them_when_installed(repo_root, tmp_path):
    pytest.importorskip("hatchling", reason="building the wheel needs hatchling (test extra)")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
            str(repo_root),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("xbar-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "xbar/device_models/sno_gas.toml" in names
    assert "xbar/device_models/rram.toml" in names
    assert any(n.startswith("xbar/circuits/") for n in names)
    assert "xbar/py.typed" in names  # typed package
    import xbar

    assert wheel.name.startswith(f"xbar-{xbar.__version__}-")  # one version, from __init__
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    code = (
        "import xbar.resources as r, xbar.devices as d; "
        "print(r.device_models_dir()); print(d.load_card('sno_gated').name)"
    )
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=env,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    assert out[0] == str(site / "xbar" / "device_models")
    assert out[1] == "sno_gated"


def test_ci_runs_exactly_the_readme_s_test_command(repo_root):
    readme = (repo_root / "README.md").read_text().splitlines()
    (command,) = [line for line in readme if line.startswith('pip install -e ".[test]"')]
    ci = (repo_root / ".ci" / "run").read_text().splitlines()
    assert command in ci
    assert ci.index(command) == len(ci) - 1, "the test command is the last line of .ci/run"
