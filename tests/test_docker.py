"""docker/: what can be checked without a Docker engine (none runs here): the Dockerfile lints
clean with hadolint, the compose file validates against the compose specification, and the
commands it runs parse with the project's own command lines (so the file cannot drift from
them); the image installs the lock, with the extras its two services need."""

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import yaml
from conftest import EXTRAS, ROOT, extra_modules, run_without

DOCKER = ROOT / "docker"
BIN = Path(sys.executable).parent


def tool(name: str) -> str:
    path = shutil.which(name) or str(BIN / name)
    assert Path(path).exists(), f"{name} is installed by the test extra (pyproject.toml)"
    return path


def test_dockerfile_lints_clean():
    proc = subprocess.run([tool("hadolint"), str(DOCKER / "Dockerfile")], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_compose_file_follows_the_compose_spec():
    proc = subprocess.run([tool("check-jsonschema"), "--builtin-schema", "vendor.compose-spec",
                           str(DOCKER / "compose.yaml")], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_compose_commands_parse_with_our_command_lines():
    from companion.cli import build_parser as companion_parser
    from plant_bridge.cli import build_parser as bridge_parser

    services = yaml.safe_load((DOCKER / "compose.yaml").read_text())["services"]
    parsers = {"companion": companion_parser(), "plant-bridge": bridge_parser()}
    for name, service in services.items():
        argv = shlex.split(service["command"])
        assert argv[0] == name
        parsers[name].parse_args(argv[1:])  # exits (SystemExit) on an unknown option


def test_image_installs_the_lock_with_what_the_services_run():
    text = (DOCKER / "Dockerfile").read_text()
    uv = re.search(r"^UV_VERSION := (\S+)$", (ROOT / "Makefile").read_text(), re.M)
    assert uv and f"pip install --no-cache-dir uv=={uv[1]} " in text  # the Makefile's uv
    sync = re.search(r"uv sync ([^&\n\\]*)", text)
    assert sync, "the image installs with uv sync"
    args = sync[1].split()
    assert "--locked" in args and re.search(r"^COPY pyproject.toml uv.lock ", text, re.M)
    extras = {args[i + 1] for i, a in enumerate(args) if a == "--extra"}
    assert extras == {"sim"}  # the fake vehicle; the companion needs the base only
    # both services' command lines start with what the image installs: the other extras and
    # the ground package unimportable
    missing = extra_modules(*(set(EXTRAS) - extras)) | {"mission"}
    for cli in ("companion.cli", "plant_bridge.cli"):
        proc = run_without(missing, f"""
            import runpy, sys
            sys.argv = ["{cli}", "--help"]
            runpy.run_module("{cli}", run_name="__main__")
        """)
        assert proc.returncode == 0 and proc.stdout.startswith("usage:"), proc.stderr[-3000:]
