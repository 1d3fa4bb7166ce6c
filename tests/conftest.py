"""Shared test helpers: free loopback ports, MAVProxy's executable, Python with the modules of
some extras made unimportable."""

import os
import socket
import subprocess
import sys
import textwrap
import tomllib
from importlib.metadata import packages_distributions, requires
from pathlib import Path

import pytest
from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parents[1]
EXTRAS = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
# make installs MAVProxy with its whole dependency set into an environment of its own
MAVPROXY = ROOT / ".venv-mavproxy" / "bin" / "mavproxy.py"


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def udp_port() -> int:
    return free_udp_port()


@pytest.fixture(scope="session")
def mavproxy() -> str:
    """MAVProxy's script in .venv-mavproxy (run it directly: its shebang is that env's Python);
    skipped with the reason outside CI, a failure in CI."""
    if MAVPROXY.exists():
        return str(MAVPROXY)
    reason = f"{MAVPROXY} missing: `make install` (or `make test`) installs it from mavproxy.lock"
    if os.environ.get("CI"):
        pytest.fail(reason)
    pytest.skip(reason)


def _canonical(name: str) -> str:
    return name.lower().replace("_", "-")


def extra_modules(*extras: str) -> set[str]:
    """Top-level modules of the distributions that these extras of pyproject.toml name, with
    the distributions their own extras add (dask[distributed]: distributed)."""
    names = set()
    for r in (Requirement(r) for extra in extras for r in EXTRAS[extra]):
        names.add(_canonical(r.name))
        for dep in map(Requirement, requires(r.name) or []):
            if dep.marker and any(dep.marker.evaluate({"extra": e}) for e in r.extras):
                names.add(_canonical(dep.name))
    return {module for module, dists in packages_distributions().items()
            if any(_canonical(d) in names for d in dists)}


def run_without(modules: set[str], code: str) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter where importing any of ``modules`` (top-level names)
    raises ModuleNotFoundError, as if they were not installed."""
    blocker = textwrap.dedent(f"""
        import importlib.abc, sys
        BLOCKED = {sorted(modules)!r}
        class Blocker(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in BLOCKED:
                    raise ModuleNotFoundError(f"{{name}}: not installed here", name=name)
        sys.meta_path.insert(0, Blocker())
    """)
    return subprocess.run([sys.executable, "-c", blocker + textwrap.dedent(code)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
