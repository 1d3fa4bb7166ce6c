"""The in-process design check: a short default-like flight of the shipped c172p design."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

import companion.controller_config
from mission.inprocess import fly
from mission.scenario import load_scenario

# the module's own file, not mission.scenario.DESIGNS (see tests/mission/test_design.py)
DESIGNS = Path(companion.controller_config.__file__).parent / "designs"

# 40 s: the default flight's bank pattern (0, +30, -30, 0 deg) compressed to 6 s per step and
# flown twice, the aileron fault (60 % loss, as in the default scenario) moved from 90 s to
# 12 s, airspeed and altitude held at trim
SHORT_SCENARIO = """
name = "short"
duration_s = 40.0
[aircraft]
name = "c172p"
airspeed_mps = 50.0
altitude_m = 1000.0
[controller]
file = "c172p.toml"
law = "ir_mrac"
[metrics]
fault_t_s = 12.0
airspeed_step = [20.0, 40.0]
altitude_step = [20.0, 40.0]
[[command]]
t_s = 0.0
bank_deg = 0.0
[[command]]
t_s = 2.0
bank_deg = 30.0
[[command]]
t_s = 8.0
bank_deg = -30.0
[[command]]
t_s = 14.0
bank_deg = 0.0
[[command]]
t_s = 20.0
bank_deg = 30.0
[[command]]
t_s = 26.0
bank_deg = -30.0
[[command]]
t_s = 32.0
bank_deg = 0.0
[[fault]]
t_s = 12.0
name = "SIM_AIL_LOSS"
value = 0.6
"""


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scenario")
    shutil.copy(DESIGNS / "c172p.toml", folder / "c172p.toml")
    path = folder / "short.toml"
    path.write_text(SHORT_SCENARIO)
    return load_scenario(path)


@pytest.fixture(scope="module")
def flights(scenario):
    return {law: fly(scenario, law=law) for law in ("nominal", "ir_mrac")}


def test_ir_mrac_tracks_the_reference_model(flights):
    """The issue's targets are for the 240 s default flight (bank RMS against the reference
    model <= 2 deg before / 3 deg after the fault, sideslip <= 3 deg; measured there 0.10 /
    0.31 / 0.20 deg). Here 1.0 / 1.5 / 1.5 deg (measured 0.17 / 0.85 / 0.10): tighter than the
    issue's numbers, so a broken design fails, with room for the short flight spending most of
    its post-fault time in the first manoeuvres after the loss, while IR-MRAC is still
    learning it (the after-fault RMS is three times the full flight's)."""
    m = flights["ir_mrac"].metrics
    assert m["bank_rms_before_deg"] <= 1.0
    assert m["bank_rms_after_deg"] <= 1.5
    assert m["sideslip_peak_deg"] <= 1.5
    # altitude and airspeed held by the energy controller while banking 30 deg
    assert m["alt_excursion_m"] <= 3.0
    assert m["airspeed_excursion_mps"] <= 1.5


def test_adaptive_advantage_after_the_fault(flights):
    """With 60 % of the aileron effectiveness lost, the fixed-gain law tracks its reference
    model worse than IR-MRAC: at least 1.5x here (measured 2.0x: 1.74 vs 0.85 deg; 2.7x on the
    full default flight, where the issue asks for 2x)."""
    nominal = flights["nominal"].metrics["bank_rms_after_deg"]
    adaptive = flights["ir_mrac"].metrics["bank_rms_after_deg"]
    assert nominal >= 1.5 * adaptive


def test_bank_follows_the_command(flights):
    """Outcome a pilot sees: 4 s after each step the bank is within 3 deg of the command."""
    s = flights["ir_mrac"].series
    for t_cmd, bank in ((2.0, 30.0), (8.0, -30.0), (20.0, 30.0), (26.0, -30.0)):
        i = np.searchsorted(s["t"], t_cmd + 4.0)
        assert abs(s["bank_deg"][i] - bank) < 3.0


def test_series_and_timing_reported(flights):
    r = flights["ir_mrac"]
    assert r.frames == 2000
    assert r.series["t"][-1] == pytest.approx(39.98)
    assert np.all(np.isfinite(r.series["bank_ref_deg"]))
    assert r.controller_step_s > 0.0


def test_link_impairments_are_named_as_not_flown(tmp_path):
    """A scenario made for a link (SIM_LINK_* at t = 0) flies in process without one, and says
    so, instead of stopping on a parameter the plant does not have."""
    scn = tmp_path / "link.toml"
    scn.write_text(Path("mission/scenarios/short.toml").read_text()
                   + '\n[[fault]]\nt_s = 0\nname = "SIM_LINK_LAT_MS"\nvalue = 20\n')
    result = fly(scn, law="nominal", duration_s=1.0)
    assert result.frames == 50
    assert result.notes == ["no link in process: SIM_LINK_LAT_MS not flown"]
