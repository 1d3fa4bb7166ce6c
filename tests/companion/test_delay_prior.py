"""The margin gate's prior (``[safety] delay_prior``): what flies until the loop delay is
measured, the return to the law once it is (``FlightController.resume_law``), and the pitch
loop's margin."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_margin_gate import _config, _est, _fly, _said, delayed_short_flight

import companion.controller_config
from companion.config import ConfigError
from companion.controller_config import load_controller
from companion.core import FlightController
from companion.delay_estimate import DelayEstimate
from companion.gain_bands import PITCH, LawMargin
from companion.margin_gate import MarginGate, decide

DESIGN = Path(companion.controller_config.__file__).parent / "designs" / "c172p.toml"
NOT_READY = DelayEstimate(link_s=0.01, actuator_s=0.05, confidence=0.01, ready=False)


@pytest.fixture(scope="module")
def shipped():
    return load_controller(DESIGN)


def test_the_prior_until_the_delay_is_measured(shipped):
    nominal = _config(shipped, delay_prior="nominal")
    for estimate in (None, NOT_READY, DelayEstimate(link_s=0.02, ready=True)):
        d = decide(nominal, estimate)
        assert d.kind == "prior" and "flying the nominal law until it is, then ir_mrac" in d.text
    assert decide(nominal, _est(0.06)).kind == "band"  # measured: the prior is over
    assert decide(_config(shipped, delay_prior="file"), None).kind == "none"
    assert decide(_config(shipped, law="nominal", delay_prior="nominal"), None).kind == "none"
    # "band": the last band holding the law, only if the law's no-harm margin reaches its top
    band = decide(_config(shipped, delay_prior="band"), None)
    assert band.kind == "band" and band.prior and band.band.max_delay_s == 0.08
    assert "until it is" in band.text
    short = _config(shipped, delay_prior="band")
    short = replace(short, delay_design=replace(short.delay_design, margins={
        "ir_mrac": LawMargin(0.156, 0.07)}))
    assert decide(short, None).kind == "prior"
    unmeasured = replace(short, delay_design=replace(short.delay_design, margins={}))
    assert decide(unmeasured, None).kind == "band"  # no margin says it does harm there
    no_band = replace(short, delay_design=replace(short.delay_design, bands=()))
    assert decide(no_band, None).kind == "prior"


def test_a_delay_prior_not_known_is_one_line(shipped, tmp_path):
    text = DESIGN.read_text().replace('on_margin = "nominal"',
                                      'on_margin = "nominal"\ndelay_prior = "guess"')
    (tmp_path / "c.toml").write_text(text)
    with pytest.raises(ConfigError, match="delay_prior"):
        load_controller(tmp_path / "c.toml")


@pytest.mark.parametrize("compiled", [True, False])
def test_nominal_prior_then_the_band_started_afresh(shipped, compiled):
    """Before the estimate: exactly the nominal law; at the estimate the law resumes without a
    jump (its command is the nominal one at its first step), then adapts with the band's
    gains; an estimate not ready later changes nothing."""
    config = _config(shipped, delay_prior="nominal")
    gate, said = MarginGate(config, longitudinal=False), []
    ctl = FlightController(config, longitudinal=False, compiled=compiled)
    twin = FlightController(config.with_law("nominal"), longitudinal=False, compiled=compiled)
    gate.update(None, ctl, True, said.append)
    assert ctl.lateral.fallen_back and len(said) == 1 and "not measured yet" in said[0]
    for k in range(0, 200, 50):
        ours, theirs = _fly(ctl, 50, k), _fly(twin, 50, k)
        gate.update(NOT_READY, ctl, True, said.append)
        assert [u["aileron"] for u in ours] == [u["aileron"] for u in theirs]
    gate.update(_est(0.06), ctl, True, said.append)
    assert not ctl.lateral.fallen_back and ctl.lateral.design.gains.ir_mrac.Gamma == 2.0
    assert len(said) == 2 and "0.04..0.08 s band" in said[1]
    first, nominal_first = _fly(ctl, 1, 200)[0], _fly(twin, 1, 200)[0]
    for s in ("aileron", "rudder"):
        assert first[s] == pytest.approx(nominal_first[s], abs=1e-9)
    later = np.array([u["aileron"] for u in _fly(ctl, 300, 201)])
    nominal_later = np.array([u["aileron"] for u in _fly(twin, 300, 201)])
    assert np.max(np.abs(later - nominal_later)) > 1e-4  # the law adapts again
    assert ctl.lateral.law.internals()["W_hat"].any()
    gate.update(NOT_READY, ctl, True, said.append)
    assert not ctl.lateral.fallen_back and len(said) == 2


def test_band_prior_flies_the_most_cautious_gains_then_the_estimates_band(shipped):
    config = _config(shipped, delay_prior="band")
    gate, said = MarginGate(config, longitudinal=False), []
    ctl = FlightController(config, longitudinal=False)
    gate.update(None, ctl, True, said.append)
    assert not ctl.lateral.fallen_back and ctl.lateral.design.gains.ir_mrac.Gamma == 2.0
    before = _fly(ctl, 50)[-1]
    assert ctl.lateral.law.internals()["W_hat"].any()
    gate.update(_est(0.03), ctl, True, said.append)  # below every band: the file's gains
    assert ctl.lateral.design.gains.ir_mrac.Gamma == shipped.lateral.gains.ir_mrac.Gamma
    assert len(said) == 2 and "file's gains" in said[1]
    # the prior's states were learned at a guessed delay: the law starts afresh, bumpless
    after = _fly(ctl, 1, 50)[0]
    assert not ctl.lateral.law.internals()["W_hat"].any()
    assert abs(after["aileron"] - before["aileron"]) < 0.01
    # the estimate in the prior's own band: the law goes on in place, its states kept
    same, ctl = MarginGate(config, longitudinal=False), FlightController(config, False)
    same.update(None, ctl, True, said.append)
    _fly(ctl, 50)
    weights = ctl.lateral.law.internals()["W_hat"].copy()
    same.update(_est(0.06), ctl, True, said.append)
    np.testing.assert_array_equal(ctl.lateral.law.internals()["W_hat"], weights)
    assert weights.any() and not ctl.lateral.fallen_back


def test_a_margin_fallback_is_not_undone_by_the_prior_ending(shipped):
    config = _config(shipped, delay_prior="nominal")
    gate, said = MarginGate(config, longitudinal=False), []
    ctl = FlightController(config, longitudinal=False)
    gate.update(None, ctl, True, said.append)
    _fly(ctl, 20)
    gate.update(_est(0.1), ctl, True, said.append)  # beyond ir_mrac's no-harm margin 90 ms
    assert ctl.lateral.fallen_back and "flying the nominal law" in said[-1]
    gate.update(_est(0.06), ctl, True, said.append)
    assert ctl.lateral.fallen_back  # nominal until the next engagement


def test_beyond_the_pitch_loops_margin_every_law_is_refused(shipped):
    for law in ("nominal", "ir_mrac"):
        config = _config(shipped, law=law)
        config = replace(config, delay_design=replace(config.delay_design, margins={
            **config.delay_design.margins, PITCH: LawMargin(stable_s=0.12)}))
        refused = decide(config, _est(0.125))
        assert refused.kind == "refuse" and "pitch loop's stable margin 120 ms" in refused.text
        assert decide(config, _est(0.125), longitudinal=False).kind != "refuse"
        assert decide(config, _est(0.115)).kind != "refuse"


def _untold_flight(tmp_path, law, delay_prior):
    """The short scenario over the pipe, 100 ms of actuator delay in the plant not told (the
    shipped "auto"): 8 s, over before the estimate is ready."""
    shipped = load_controller(DESIGN)
    config = replace(shipped, safety=replace(shipped.safety, delay_prior=delay_prior))
    return delayed_short_flight(tmp_path, config, law)


def test_closed_loop_prior_flies_the_nominal_law_and_says_so(tmp_path):
    prior = _untold_flight(tmp_path, "ir_mrac", "nominal")
    said = _said(tmp_path, "not measured yet")
    assert len(said) == 1 and said[0][0] < 0.5
    assert said[0][1].endswith("loop delay not measured yet: flying the nominal law until it "
                               "is, then ir_mrac")
    assert prior["disengagements"] == [] and prior["engaged_fraction"] > 0.99
    nominal = _untold_flight(tmp_path, "nominal", "nominal")
    for key in ("bank_rms_before_deg", "bank_rms_after_deg"):
        assert prior[key] == pytest.approx(nominal[key], abs=1e-9)


def test_closed_loop_band_prior_says_which_band(tmp_path):
    _untold_flight(tmp_path, "ir_mrac", "band")
    said = _said(tmp_path, "not measured yet")
    assert len(said) == 1 and said[0][0] < 0.5
    assert said[0][1].endswith("ir_mrac with the gains of the 0.09..0.13 s band until it is")
