"""The install: the companion runs from the base distribution alone (what flies on the aircraft:
numpy, scipy, pymavlink, pyserial), and the installed environment has no broken requirement."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from conftest import EXTRAS, ROOT, extra_modules, run_without

UV = ROOT / ".venv-uv" / "bin" / "uv"
CHROMIUM = "/usr/bin/chromium"

# every companion module imported, then its command line as a user runs it
COMPANION_RUN = textwrap.dedent("""
    import importlib, pkgutil, runpy, sys
    import companion
    for m in pkgutil.walk_packages(companion.__path__, "companion."):
        importlib.import_module(m.name)
    sys.argv = ["companion", "--help"]
    runpy.run_module("companion.cli", run_name="__main__")
""")


def test_companion_imports_nothing_from_the_extras_or_the_ground():
    blocked = extra_modules(*EXTRAS) | {"mission", "plant_bridge"}
    assert {"jsbsim", "matplotlib", "dask", "distributed", "plotly", "pyulog"} <= blocked
    proc = run_without(blocked, COMPANION_RUN)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.startswith("usage: companion")


def test_base_install_runs_the_companion(tmp_path):
    """A real environment with the base distribution only, from the locked versions: installed
    offline from uv's cache (which `make install` filled), so no registry is asked."""
    if not UV.exists():
        pytest.skip(f"{UV} missing (make install puts uv there)")
    src = tmp_path / "src"  # a copy, so that the build leaves nothing in the work tree
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info")
    for package in ("companion", "plant_bridge", "mission"):
        shutil.copytree(ROOT / package, src / package, ignore=ignore)
    for name in ("pyproject.toml", "README.md", "uv.lock"):
        shutil.copy(ROOT / name, src / name)
    base = tmp_path / "base"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(base)], check=True,
                   timeout=120)
    python = base / "bin" / "python"
    env = dict(os.environ, UV_PROJECT_ENVIRONMENT=str(base))
    proc = subprocess.run([UV, "sync", "--locked", "--offline", "--no-editable", "--quiet"],
                          cwd=src, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for module in ("jsbsim", "matplotlib", "dask", "plotly", "pyulog"):
        probe = subprocess.run([python, "-c", f"import {module}"], capture_output=True,
                               timeout=60)
        assert probe.returncode != 0, f"{module} is in the base install"
    # serial connection strings (/dev/ttyACM0:57600): pymavlink opens them with pyserial
    assert subprocess.run([python, "-c", "import serial"], timeout=60).returncode == 0
    proc = subprocess.run([base / "bin" / "companion", "--help"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.startswith("usage: companion"), proc.stderr
    # outside the source tree, so that the installed copy is the one imported
    proc = subprocess.run([python, "-c", COMPANION_RUN], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]


def test_no_broken_requirements():
    proc = subprocess.run([sys.executable, "-m", "pip", "check"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_playwright_drives_the_system_chromium():
    """The test extra's playwright with Debian's Chromium (no browser download of its own)."""
    if not Path(CHROMIUM).exists():
        reason = f"{CHROMIUM} not installed (scripts/install-chromium.sh installs it)"
        if os.environ.get("CI"):
            pytest.fail(reason)
        pytest.skip(reason)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page()
        page.set_content("<p id='x'>rendered</p>")
        assert page.inner_text("#x") == "rendered"
        browser.close()
