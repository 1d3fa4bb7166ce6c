"""Loading a JSBSim model: resolving a name or path, and JSBSim's log captured into a string."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import jsbsim


class LogCapture(jsbsim.FGLogger):
    """Collects JSBSim's log messages (e.g. "udot doesn't appear to be trimmable")."""

    def __init__(self) -> None:
        super().__init__()
        self.lines: list[str] = []

    def set_level(self, level: jsbsim.LogLevel) -> None:
        pass

    def message(self, message: str) -> None:
        self.lines.append(message.strip())

    def file_location(self, filename: str, line: int) -> None:
        pass

    def format(self, format: jsbsim.LogFormat) -> None:  # noqa: A002 (FGLogger's name)
        pass

    def flush(self) -> None:
        pass

    def text(self) -> str:
        return "; ".join(line for line in self.lines if line)


@contextmanager
def captured_jsbsim_log() -> Iterator[LogCapture]:
    """Route JSBSim's console messages into a list for the duration (restoring the logger)."""
    previous = jsbsim.get_logger()
    capture = LogCapture()
    jsbsim.set_logger(capture)
    try:
        yield capture
    finally:
        jsbsim.set_logger(previous)


def resolve_aircraft(aircraft: str) -> tuple[str, Path, Path, Path]:
    """(model name, source XML, engine folder, systems folder) of a model name or path."""
    package = Path(jsbsim.get_default_root_dir())
    aircraft = str(aircraft)
    as_path = Path(aircraft).expanduser()
    if as_path.is_dir():
        xml = as_path / f"{as_path.name}.xml"
    elif "/" in aircraft or "\\" in aircraft or as_path.suffix:
        xml = as_path
    else:
        xml = package / "aircraft" / aircraft / f"{aircraft}.xml"
    if not xml.is_file() or xml.suffix != ".xml":
        known = sorted(p.name for p in (package / "aircraft").iterdir() if p.is_dir())
        raise ValueError(
            f"unknown JSBSim aircraft {aircraft!r}: not a model of the jsbsim package "
            f"(e.g. c172p, c172x, F4N, J3Cub; {len(known)} in {package / 'aircraft'}) nor an "
            f"aircraft folder holding <name>/<name>.xml or an aircraft XML file"
        )
    xml = xml.resolve()
    own_root = xml.parent.parent.parent
    engine = own_root / "engine" if (own_root / "engine").is_dir() else package / "engine"
    systems = own_root / "systems" if (own_root / "systems").is_dir() else package / "systems"
    return xml.stem, xml, engine, systems
