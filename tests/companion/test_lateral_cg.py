"""Chapter 7's CG-MRAC as the companion's lateral law ``cg_mrac`` (companion.lateral)."""

from __future__ import annotations

import numpy as np
import pytest

from companion.cli import build_parser as companion_parser
from companion.controller_config import load_controller
from companion.lateral import LAWS, CCFLateralLaw, LateralLoop, steady_state_map
from mission.cli import build_parser as mission_parser

DESIGN = "companion/designs/c172p.toml"


@pytest.fixture(scope="module")
def config():
    return load_controller(DESIGN).with_law("cg_mrac")


def test_builds_from_shipped_design_with_ccf_and_reference_model(config):
    loop = LateralLoop(config.lateral)
    law = loop.law
    assert isinstance(law, CCFLateralLaw)
    ccf = law.ccf
    A_p, B_p = config.lateral.A_p, config.lateral.B_p
    # Eq 7.28: T A_p T^-1 is two integrator chains, T B_p = B_0 (rounding only)
    np.testing.assert_allclose(ccf.T @ B_p, ccf.B_0, atol=1e-9)
    np.testing.assert_allclose((ccf.T @ A_p @ ccf.T_inv)[[0, 2]], ccf.A_0[[0, 2]], atol=1e-9)
    # the CCF command settles the reference model at the trimmed state of the command:
    # x_r(inf) = [r_1, 0, r_2, 0] and T^-1 of it has the commanded sideslip and bank
    cmd = np.array([np.radians(1.0), np.radians(30.0)])
    r = law.R @ cmd
    x_ss = -np.linalg.solve(ccf.design.A_r, ccf.design.B_r @ r)
    np.testing.assert_allclose(x_ss, [r[0], 0.0, r[1], 0.0], atol=1e-12)
    xp_ss = ccf.T_inv @ x_ss
    np.testing.assert_allclose(xp_ss[[0, 3]], cmd, rtol=1e-9)
    np.testing.assert_allclose(xp_ss, steady_state_map(A_p, B_p) @ cmd, rtol=1e-9, atol=1e-12)
    # one step from trim with a bank command: finite, aileron in the commanded direction
    u = loop.step(np.zeros(4), cmd, np.zeros(2), hold_integrators=False)
    assert np.all(np.isfinite(u)) and u[0] > 0
    info = loop.internals()
    assert info["x_r"].shape == (4,) and info["x_r_ccf"].shape == (4,)


def test_misspelt_cg_gain_is_refused(tmp_path):
    from pathlib import Path

    from companion.config import ConfigError

    path = tmp_path / "c.toml"
    path.write_text(Path(DESIGN).read_text().replace("[lateral.gains.cg_mrac]\n",
                                                     "[lateral.gains.cg_mrac]\nomega_fi = 9.0\n"))
    with pytest.raises(ConfigError, match="lateral.gains.cg_mrac.omega_fi"):
        load_controller(path)


def test_law_is_selectable_everywhere_laws_is_used():
    assert "cg_mrac" in LAWS
    assert companion_parser().parse_args(["--law", "cg_mrac"]).law == "cg_mrac"
    args = mission_parser().parse_args(["fly", "--law", "cg_mrac"])
    assert args.law == "cg_mrac"  # mission.fly.fly checks it against LAWS
    with pytest.raises(SystemExit):
        companion_parser().parse_args(["--law", "cg_mrc"])


def test_short_default_flight_tracks_bank_step(config):
    """30 s of the default scenario in process (c172p, JSBSim): wings level, then a +30 deg
    bank step at 15 s, with the energy controller on throttle and elevator; the law from the
    start (``delay_prior = "file"``: the shipped prior flies the nominal law until the delay is
    measured, at 15.5 s, in the middle of the step)."""
    from dataclasses import replace

    from mission.inprocess import fly

    config = replace(config, safety=replace(config.safety, delay_prior="file"))
    result = fly(None, law="cg_mrac", config=config, duration_s=30.0)
    s, m = result.series, result.metrics
    err = s["bank_deg"] - s["bank_ref_deg"]
    assert np.all(np.isfinite(err))
    # measured 0.013 deg RMS and 0.11 deg peak error against the law's own reference
    # (ir_mrac: 0.10 deg RMS before the fault on the full flight): 0.1 / 1 deg leave room for
    # JSBSim and platform differences while failing on a law that follows the step loosely
    assert m["bank_rms_before_deg"] < 0.1
    assert np.abs(err).max() < 1.0
    # the step is reached: the reference (2 s rise) has settled by 29 s, bank within 0.5 deg
    late = s["t"] >= 25.0
    assert np.abs(s["bank_deg"][late] - 30.0).max() < 0.5
    # sideslip held near zero (measured peak 0.014 deg) and the surfaces far from their stops
    # (measured |aileron| 0.35, |rudder| 0.17 absolute)
    assert m["sideslip_peak_deg"] < 0.3
    assert np.abs(s["aileron"]).max() < 0.8 and np.abs(s["rudder"]).max() < 0.8
