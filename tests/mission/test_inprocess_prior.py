"""In-process flights fly the margin gate's prior as the loop does (``mission.inprocess``)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import companion.controller_config
from companion.controller_config import load_controller
from mission.inprocess import fly

DESIGNS = Path(companion.controller_config.__file__).parent / "designs"
SHORT = Path(__file__).resolve().parents[2] / "mission" / "scenarios" / "short.toml"


@pytest.fixture(scope="module")
def shipped():
    return load_controller(DESIGNS / "c172p.toml")


def _prior(config, how):
    return replace(config, safety=replace(config.safety, delay_prior=how))


def test_until_the_estimate_the_nominal_prior_is_the_nominal_law(shipped):
    prior = fly(SHORT, law="ir_mrac", config=_prior(shipped, "nominal"))
    assert not prior.delay.ready  # 8 s: the estimate is not ready, the prior flies throughout
    nominal = fly(SHORT, law="nominal", config=shipped)
    for name in ("aileron", "rudder", "bank_deg", "bank_ref_deg"):  # the reference flown
        np.testing.assert_array_equal(prior.series[name], nominal.series[name])
    assert any("flying the nominal law until it is" in n for n in prior.notes)


def test_the_band_prior_flies_the_last_bands_gains(shipped):
    band = fly(SHORT, law="ir_mrac", config=_prior(shipped, "band"))
    assert any("0.09..0.13 s band until it is" in n for n in band.notes)
    last = shipped.delay_design.bands[-1].gains["ir_mrac"]
    cautious = replace(shipped, lateral=replace(shipped.lateral, gains=replace(
        shipped.lateral.gains, ir_mrac=last)))
    told = fly(SHORT, law="ir_mrac", config=_prior(cautious, "file"))
    np.testing.assert_array_equal(band.series["aileron"], told.series["aileron"])
    files = fly(SHORT, law="ir_mrac", config=_prior(shipped, "file"))
    assert np.max(np.abs(files.series["aileron"] - band.series["aileron"])) > 1e-4
