"""The margin gate (``companion.margin_gate``): its decision for constructed delay estimates,
what it does to a real ``FlightController`` (retune keeping the state, fall back to nominal),
and that each change is said once."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import companion.controller_config
from companion.controller_config import load_controller
from companion.core import Commands, FlightController, Measurement
from companion.delay_estimate import DelayEstimate
from companion.gain_bands import DelayDesign, GainBand, LawMargin
from companion.loop_delay import LoopDelay
from companion.margin_gate import MarginGate, decide

DESIGN = Path(companion.controller_config.__file__).parent / "designs" / "c172p.toml"


@pytest.fixture(scope="module")
def shipped():
    return load_controller(DESIGN)


def _config(shipped, on_margin="nominal", law="ir_mrac", delay_prior="file"):
    g = shipped.lateral.gains.ir_mrac
    tables = DelayDesign(
        bands=(GainBand(0.04, 0.08, {"ir_mrac": replace(g, Gamma=2.0)}),),
        margins={"ir_mrac": LawMargin(stable_s=0.156, no_harm_s=0.09),
                 "nominal": LawMargin(stable_s=0.15)})
    return replace(shipped.with_law(law), delay_design=tables,
                   safety=replace(shipped.safety, on_margin=on_margin, delay_prior=delay_prior))


def _est(total, ready=True):
    return DelayEstimate(link_s=0.01, actuator_s=total - 0.01, confidence=0.9, ready=ready)


def test_decisions_follow_the_delay(shipped):
    config = _config(shipped)
    assert decide(config, None).kind == "none" and decide(config, None).text == ""
    assert decide(config, _est(0.06, ready=False)).kind == "none"
    assert decide(config, DelayEstimate(link_s=0.02)).kind == "none"  # total unknown
    assert decide(config, _est(0.03)).kind == "shipped"
    band = decide(config, _est(0.06))
    assert band.kind == "band" and band.band.gains["ir_mrac"].Gamma == 2.0
    assert "60 ms" in band.text and "0.04..0.08 s band" in band.text
    beyond = decide(config, _est(0.085))  # between the last band and the margin: its gains
    assert beyond.kind == "band" and beyond.band.gains["ir_mrac"].Gamma == 2.0
    fallback = decide(config, _est(0.1))
    assert fallback.kind == "nominal" and "no-harm margin 90 ms" in fallback.text
    assert decide(config, _est(0.16)).kind == "refuse"  # beyond the nominal law's own margin
    refuse = decide(_config(shipped, "refuse"), _est(0.1))
    assert refuse.kind == "refuse" and "ir_mrac refused" in refuse.text


def test_a_measured_downlink_counts_against_the_margins(shipped):
    """With the clocks aligned by TIMESYNC the downlink is measured: a sample's age costs the
    loop as much as an override's, and the margins were measured with all of it after the
    command."""
    config = _config(shipped)
    est = replace(_est(0.06), downlink_s=0.04)
    assert est.total_s == pytest.approx(0.06) and est.margin_s == pytest.approx(0.10)
    assert decide(config, est).kind == "nominal"  # 100 ms: beyond the no-harm margin 90 ms
    assert decide(config, _est(0.06)).kind == "band"  # downlink unknown: the total


def test_the_nominal_law_is_gated_only_by_its_stable_margin(shipped):
    config = _config(shipped, law="nominal")
    assert decide(config, _est(0.1)).kind == "shipped"
    assert decide(config, _est(0.16)).kind == "refuse"


def test_told_delay_stands_for_the_actuator_part(shipped):
    assert LoopDelay(shipped).in_force.ready is False  # shipped: "auto", nothing measured yet
    told = LoopDelay(replace(shipped, actuators=replace(shipped.actuators, input_delay_s=0.05)))
    assert told.in_force.ready and told.in_force.total_s == pytest.approx(0.05)


def _fly(controller, frames, start=0):
    """Steps of a bank-step flight on made-up (but consistent) measurements."""
    cfg = controller.config
    m = cfg.longitudinal.model
    out = []
    for k in range(start, start + frames):
        t = 0.02 * k
        phi = 0.3 * np.sin(0.8 * t)
        meas = Measurement(roll=phi, pitch=m.theta_rad, p=0.24 * np.cos(0.8 * t), q=0.0,
                           r=0.05 * phi, airspeed=cfg.longitudinal.trim_airspeed_cas_mps,
                           altitude=m.altitude_m, climb=0.0, alpha=m.alpha_rad,
                           beta=0.01 * np.sin(1.3 * t),
                           applied={"aileron": cfg.trim.aileron + 0.05 * np.sin(0.8 * t),
                                    "elevator": cfg.trim.elevator, "rudder": cfg.trim.rudder,
                                    "throttle": cfg.trim.throttle})
        out.append(controller.step(meas, Commands(bank_rad=0.5, airspeed_mps=meas.airspeed,
                                                  altitude_m=m.altitude_m)))
    return out


def test_gate_applies_each_change_once_and_says_it_once(shipped):
    config = _config(shipped)
    gate, said = MarginGate(config), []
    ctl = FlightController(config, longitudinal=False)
    _fly(ctl, 10)
    assert gate.update(None, ctl, True, said.append) is None and said == []
    gate.update(_est(0.06), ctl, True, said.append)
    assert ctl.lateral.design.gains.ir_mrac.Gamma == 2.0 and len(said) == 1
    design = ctl.lateral.design
    gate.update(_est(0.061), ctl, True, said.append)  # the same decision: nothing again
    assert ctl.lateral.design is design and len(said) == 1
    gate.update(_est(0.03), ctl, True, said.append)  # back below the band: the file's gains
    assert ctl.lateral.design.gains.ir_mrac.Gamma == shipped.lateral.gains.ir_mrac.Gamma
    assert "with the file's gains" in said[-1] and len(said) == 2
    gate.update(_est(0.1), ctl, True, said.append)
    assert ctl.lateral.fallen_back and "flying the nominal law" in said[-1]
    gate.update(_est(0.06), ctl, True, said.append)  # nominal until the next engagement
    assert ctl.lateral.fallen_back
    fresh = FlightController(config, longitudinal=False)
    gate.update(_est(0.06), fresh, True, said.append)
    assert fresh.lateral.design.gains.ir_mrac.Gamma == 2.0


def test_refusal_is_a_reason_said_once_when_not_engaged(shipped):
    config = _config(shipped, "refuse")
    gate, said = MarginGate(config), []
    reason = gate.update(_est(0.1), None, False, said.append)
    assert "ir_mrac refused" in reason and said == [reason]
    assert gate.update(_est(0.1), None, False, said.append) == reason and len(said) == 1
    engaged = MarginGate(config)
    assert engaged.update(_est(0.1), None, True, said.append) == reason
    assert len(said) == 1  # engaged: the disengagement says it


def _gated_flight(tmp_path, on_margin, law="ir_mrac"):
    """The short scenario over the pipe, 100 ms of actuator delay in the plant and told, the
    file saying IR-MRAC does no harm only up to 50 ms."""
    shipped = load_controller(DESIGN)
    config = replace(shipped, actuators=replace(shipped.actuators, input_delay_s=0.1),
                     safety=replace(shipped.safety, on_margin=on_margin),
                     delay_design=DelayDesign(margins={"ir_mrac": LawMargin(0.15, 0.05)}))
    return delayed_short_flight(tmp_path, config, law)


def delayed_short_flight(tmp_path, config, law):
    """``law`` of ``config`` on the short scenario over the pipe, with 100 ms of actuator delay
    in the plant from t = 0."""
    import tomllib

    from companion.controller_config import save_controller
    from companion.dataclass_toml import dumps
    from mission.fly.run import fly
    from mission.scenario import DEFAULT_SCENARIO

    save_controller(config, tmp_path / "controller.toml")
    doc = tomllib.loads((DEFAULT_SCENARIO.parent / "short.toml").read_text())
    doc["controller"]["file"] = str(tmp_path / "controller.toml")
    doc["fault"] = [{"t_s": 0.0, "name": "SIM_ACT_DELAY", "value": 0.1}, *doc["fault"]]
    path = tmp_path / "scenario.toml"
    path.write_text(dumps(doc))
    return fly(path, law, tmp_path / law, echo=False, transport="pipe")


def _said(tmp_path, phrase, law="ir_mrac"):
    """(vehicle time, text) of each STATUSTEXT of the flight holding ``phrase`` (a text longer
    than 50 bytes is one chunked series: its chunks are joined)."""
    from mission.fly.tlog import read_tlog

    texts: list[tuple[float, str]] = []
    for t, text in read_tlog(tmp_path / law / "companion.tlog").events:
        if text.startswith("companion: ") or not texts:
            texts.append((t, text))
        else:
            texts[-1] = (texts[-1][0], texts[-1][1] + text)
    return [(t, text) for t, text in texts if phrase in text]


def test_closed_loop_beyond_the_margin_falls_back_to_nominal_and_says_so(tmp_path):
    gated = _gated_flight(tmp_path, "nominal")
    said = _said(tmp_path, "no-harm margin")
    assert len(said) == 1 and said[0][0] < 0.5
    assert said[0][1].endswith("loop delay 100 ms beyond ir_mrac's no-harm margin 50 ms: "
                               "flying the nominal law")
    assert gated["disengagements"] == [] and gated["engaged_fraction"] > 0.99
    nominal = _gated_flight(tmp_path, "nominal", law="nominal")  # the same flight, nominal
    # the nominal law from the first half second, the adaptive part faded out over 1 s
    assert gated["bank_rms_before_deg"] == pytest.approx(nominal["bank_rms_before_deg"],
                                                         abs=1e-3)
    assert gated["bank_rms_after_deg"] == pytest.approx(nominal["bank_rms_after_deg"], abs=1e-3)


def test_closed_loop_beyond_the_margin_refuses_and_says_so_once(tmp_path):
    refused = _gated_flight(tmp_path, "refuse")
    said = _said(tmp_path, "no-harm margin")
    assert len(said) == 1 and said[0][0] < 0.5 and said[0][1].endswith("ir_mrac refused")
    assert refused["engaged_fraction"] == 0.0


def test_beyond_the_last_band_the_most_cautious_gains_and_no_chatter_at_an_edge(shipped):
    design = shipped.delay_design
    last = design.bands[-1]
    beyond = decide(shipped, _est(last.max_delay_s + 0.01))
    assert beyond.kind == "band" and beyond.band == last
    gate, said = MarginGate(shipped), []
    ctl = FlightController(shipped, longitudinal=False)
    _fly(ctl, 10)
    edge = last.min_delay_s
    for tau in (edge + 0.002, edge - 0.002, edge + 0.001, edge - 0.004):
        gate.update(_est(tau), ctl, True, said.append)
    assert len(said) == 1 and gate.decision.band == last  # within 5 ms of it: kept
    gate.update(_est(edge - 0.006), ctl, True, said.append)
    assert len(said) == 2 and gate.decision.band != last


def test_the_gate_decides_only_when_the_delay_changes(shipped, monkeypatch):
    # every frame asks the gate; it decides (and formats its text) only for a delay it has
    # not decided on, and acts the same as deciding every frame
    import companion.margin_gate as margin_gate

    calls = []
    monkeypatch.setattr(margin_gate, "decide", lambda *a: calls.append(a) or decide(*a))
    gate, said = MarginGate(_config(shipped)), []
    estimates = [None] * 3 + [_est(0.06)] * 5 + [replace(_est(0.06), confidence=0.5)] * 2 \
        + [_est(0.1)] * 4
    refusals = [gate.update(e, None, True, said.append) for e in estimates]
    assert len(calls) == 3  # no estimate, 60 ms (whatever its confidence), 100 ms
    assert refusals == [None] * len(estimates) and gate.decision.kind == "nominal"
    assert len(said) == 2 and "60 ms" in said[0] and "no-harm margin" in said[1]
