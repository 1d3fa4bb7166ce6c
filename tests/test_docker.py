"""docker/: what can be checked without a Docker engine (none runs here): the Dockerfile lints
clean with hadolint, the compose file validates against the compose specification, and the
commands it runs parse with the project's own command lines (so the file cannot drift from
them)."""

import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

DOCKER = Path(__file__).resolve().parents[1] / "docker"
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
