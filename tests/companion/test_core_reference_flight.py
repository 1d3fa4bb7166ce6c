"""A flight on the compiled kernels is the flight on the numpy reference.

``mission fly`` (plant-bridge and companion as two processes, lockstep over UDP on 127.0.0.1)
flies a 5 s cut of ``mission/scenarios/short.toml`` (the 20 deg bank step at 2 s, the aileron
loss at 4 s) with every lateral law, once with the companion on the compiled kernels (the
default) and once on the reference classes (``COMPANION_CONTROL=reference``, inherited by the
companion's process): every number of results.json agrees to 1e-9 and the plant's truth logs
are equal byte for byte. Both need every frame answered within the vehicle's lockstep timeout
(0.25 s; a companion stalled longer by a loaded machine has a frame flown on the last
command, a different flight: the test says so rather than compare).

Why this holds on any machine, whatever BLAS's last digits: the kernels and the reference agree
to ~1e-14 per step (``test_kernels_replay``), and the plant sees the controller only through
integer PWM overrides, the controller the plant only through float32 telemetry. A last-bit
difference changes the flight only by moving a command across a PWM step's rounding boundary
(1e-14 of a 400 us half-throw: odds ~1e-11 per command, ~5e-8 for these 5 x 250 frames x 4
channels); otherwise the plant flies the same PWMs, the truth log is the same bytes and the
metrics (rounded to 1e-6 in results.json) the same numbers.

What this guards: a lockstep vehicle re-sends frame 0 while the companion builds its
controller, and a loop that stepped every copy flew a law-dependent number of frame-0 steps
(the compiled controller, slower to build, 3; the reference 1), which moved the default
flight's metrics by up to 3.4e-3 between the two paths.
"""

from __future__ import annotations

import filecmp
import math
from pathlib import Path

import pytest

from companion.core import CONTROL_ENV
from companion.lateral import LAWS
from mission.fly import compare

ROOT = Path(__file__).resolve().parents[2]
SHORT = ROOT / "mission" / "scenarios" / "short.toml"
TOL = 1e-9


def _numbers(value, path=""):
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _numbers(v, f"{path}.{k}" if path else k)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _numbers(v, f"{path}[{i}]")
    elif isinstance(value, int | float) and not isinstance(value, bool):
        yield path, float(value)


def _short(folder: Path) -> Path:
    text = SHORT.read_text().replace("8.0", "5.0")  # the flight and its metrics' windows
    assert text.count("5.0") == 3
    path = folder / "short.toml"
    path.write_text(text)
    return path


def test_every_law_flies_the_same_flight_compiled_and_on_the_reference(tmp_path, monkeypatch):
    scn = _short(tmp_path)
    monkeypatch.setenv(CONTROL_ENV, "compiled")
    compiled = compare(scn, list(LAWS), tmp_path / "compiled", echo=False)
    monkeypatch.setenv(CONTROL_ENV, "reference")
    reference = compare(scn, list(LAWS), tmp_path / "reference", echo=False)
    for law in LAWS:
        for run in ("compiled", "reference"):  # a stall past it flies a frame unanswered
            log = (tmp_path / run / law / "bridge.log").read_text()
            assert " 0 lockstep timeouts" in log, f"{run} {law}: the vehicle did not wait " \
                "for every answer (a loaded machine): the flights are not comparable"
        a, b = dict(_numbers(compiled[law])), dict(_numbers(reference[law]))
        assert a.keys() == b.keys() and a["engaged_fraction"] > 0.9
        worst = max(a, key=lambda k: 0.0 if a[k] == b[k] else abs(a[k] - b[k]))
        assert math.isclose(a[worst], b[worst], rel_tol=0.0, abs_tol=TOL), (law, worst)
        assert filecmp.cmp(tmp_path / "compiled" / law / "truth.csv",
                           tmp_path / "reference" / law / "truth.csv", shallow=False), law


def test_the_environment_chooses_the_reference_and_a_bad_value_is_one_clear_error(monkeypatch):
    from companion.cli import controller_path
    from companion.controller_config import load_controller
    from companion.core import FlightController

    config = load_controller(controller_path("c172p"))
    monkeypatch.setenv(CONTROL_ENV, "reference")
    fc = FlightController(config)
    assert fc.lateral._law_kernel is None and not fc._compiled_energy
    assert FlightController(config, compiled=True)._compiled_energy  # an explicit choice wins
    monkeypatch.setenv(CONTROL_ENV, "numba")
    with pytest.raises(ValueError, match="COMPANION_CONTROL must be 'compiled' or 'reference', "
                                         "got 'numba'"):
        FlightController(config)
