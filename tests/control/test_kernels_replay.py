"""The compiled kernels against the numpy reference, on a recorded flight.

``data/short_flight.npz`` holds what ``FlightController.step`` was given in a real lockstep
flight (mission/scenarios/short.toml flown by ir_mrac over the in-memory pipe: a 20 deg bank
step at 2 s, the aileron effectiveness down to 60 % at 4 s; ``data/record_flight.py`` makes
it). Every frame is fed to a compiled controller and to one on the reference classes
(``compiled=False``), with each lateral law: every surface command and every internal agree
to 1e-12 (absolute, or relative above 1), through a retune and a fall back to the nominal law
too. Measured on this recording: 1.8e-14 at most (IR-MRAC's weights).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from companion.cli import controller_path
from companion.control.cmrac import CMRACGains
from companion.control.ir_mrac import IRMRACGains
from companion.control.mrac import MRACGains
from companion.controller_config import load_controller
from companion.core import Commands, FlightController, Measurement
from companion.lateral import FALLBACK_FADE_S, LAWS, CGMRACLateralGains

TOL = 1e-12
FRAMES = np.load(Path(__file__).with_name("data") / "short_flight.npz")["frames"]
SURFACES = ("aileron", "elevator", "rudder", "throttle")
SWITCH = 200  # the frame after which a retune or a fall back happens (4 s: the fault)
RETUNED = {"mrac": MRACGains(Gamma=5.0),
           "cmrac": CMRACGains(Gamma=5.0, gamma_c=2.0, omega_f=6.0),
           "ir_mrac": IRMRACGains(Gamma=5.0, gamma_1=2.0, gamma_2=10.0, gamma_m=10.0,
                                  omega_f=6.0),
           "cg_mrac": replace(CGMRACLateralGains(), omega_phi=2.0, Gamma_m=5.0, omega_f=6.0,
                              Gamma_0=4.0)}


@pytest.fixture(scope="module")
def config():
    return load_controller(controller_path("c172p"))


def _frame(row: list[float]) -> tuple[Measurement, Commands]:
    return (Measurement(*row[:10], applied=dict(zip(SURFACES, row[10:14], strict=True))),
            Commands(*row[14:18]))


def _replay(fc: FlightController, switch=None) -> list[dict[str, np.ndarray]]:
    """Every frame's commands and internals (copied), ``switch(fc)`` after frame SWITCH."""
    out = []
    for k, row in enumerate(FRAMES.tolist()):
        u = fc.step(*_frame(row))
        record = {f"u.{s}": np.array(v) for s, v in u.items()}
        record.update({k_: np.array(v, dtype=float) for k_, v in fc.internals().items()})
        out.append(record)
        if k == SWITCH and switch is not None:
            switch(fc)
    return out


def _largest_difference(a: list[dict], b: list[dict]) -> float:
    assert [sorted(r) for r in a] == [sorted(r) for r in b]  # the same names every frame
    return max(float((np.abs(ra[k] - rb[k]) / np.maximum(1.0, np.abs(ra[k]))).max())
               for ra, rb in zip(a, b, strict=True) for k in ra)


def _both(config, law: str, switch=None) -> tuple[list[dict], list[dict]]:
    cfg = config.with_law(law)
    return (_replay(FlightController(cfg, compiled=False), switch),
            _replay(FlightController(cfg), switch))


@pytest.mark.parametrize("law", LAWS)
def test_a_recorded_flight_replays_through_both_to_1e_12(config, law):
    reference, compiled = _both(config, law)
    assert _largest_difference(reference, compiled) <= TOL
    # not vacuous: the law moved the surfaces and (adaptive laws) its weights
    aileron = [r["u.aileron"] for r in compiled]
    assert np.ptp(aileron) > 0.01
    if law != "nominal":
        assert np.abs(compiled[-1]["lat.W_hat"]).max() > 1e-3


@pytest.mark.parametrize("law", sorted(RETUNED))
def test_a_retune_keeps_every_state_and_flies_the_new_gains(config, law):
    states = {}

    def retune(fc):
        states["before"] = {k: np.array(v, dtype=float) for k, v in fc.internals().items()}
        fc.retune(RETUNED[law])
        states["after"] = {k: np.array(v, dtype=float) for k, v in fc.internals().items()}

    reference, compiled = _both(config, law, retune)
    assert _largest_difference(reference, compiled) <= TOL
    assert all(np.array_equal(v, states["after"][k]) for k, v in states["before"].items())
    plain = _replay(FlightController(config.with_law(law)))
    assert _largest_difference(plain[:SWITCH + 1], compiled[:SWITCH + 1]) == 0.0
    assert plain[SWITCH + 1]["u.aileron"] != compiled[SWITCH + 1]["u.aileron"]


def test_a_retune_takes_only_the_law_s_own_gains(config):
    fc = FlightController(config.with_law("ir_mrac"))
    with pytest.raises(TypeError, match="ir_mrac takes IRMRACGains, got CMRACGains"):
        fc.retune(CMRACGains())


@pytest.mark.parametrize("law", ["mrac", "ir_mrac", "cg_mrac"])
def test_the_fall_back_to_nominal_fades_the_adaptive_part_out(config, law):
    reference, compiled = _both(config, law, FlightController.fall_back_to_nominal)
    assert _largest_difference(reference, compiled) <= TOL
    cfg = config.with_law(law)
    design, trim = cfg.lateral.design(), cfg.trim
    fade = round(FALLBACK_FADE_S * cfg.rate_hz)

    def nominal_u(record):  # Eq 2.4 on the frame's x = [x_p, z] and command
        row = FRAMES[compiled.index(record)]
        return design.nominal(record["lat.x"], np.array([row[15], row[14]]))

    # from the switch the adaptive law's contribution is held, then fades out over 1 s
    before = compiled[SWITCH]
    offset = np.array([before["u.aileron"] - trim.aileron, before["u.rudder"] - trim.rudder]) \
        - nominal_u(before)
    assert np.abs(offset).max() > 1e-3  # there was an adaptive contribution to fade
    for j in (1, 2, fade // 2, fade + 1, fade + 10):
        r = compiled[SWITCH + j]
        u = np.array([r["u.aileron"] - trim.aileron, r["u.rudder"] - trim.rudder])
        share = max(0.0, 1.0 - (j - 1) / fade)
        np.testing.assert_allclose(u, nominal_u(r) + share * offset, atol=1e-12)
    assert "lat.W_hat" not in compiled[-1] and "lat.x_r" in compiled[-1]
