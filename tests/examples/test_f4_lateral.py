"""3.5 on the F-4 lateral linear model: the printed K gives a Hurwitz reference model; with
IR-MRAC switched on, bank tracking and sideslip improve over the nominal phase, and the
weights stay bounded without high-frequency oscillation (short version: 30 s + 30 s)."""

import numpy as np
import pytest

from mission.examples import f4_lateral as ex
from plant_bridge.thesis_plants import f4_lateral as f4

T_SWITCH, T_FINAL = 30.0, 60.0  # windows 10..30 s and 40..60 s: same point of the square wave


def test_printed_K_gives_a_hurwitz_reference_model():
    A, B, _ = f4.augmented_matrices()
    eig = np.linalg.eigvals(A - B @ f4.K_PRINTED)
    assert eig.real.max() < -1.0  # slowest mode -1.24 (time constant 0.81 s)
    # flipping the integrator columns (a garble one could suspect) is unstable
    K = f4.K_PRINTED.copy()
    K[:, 4:] *= -1
    assert np.linalg.eigvals(A - B @ K).real.max() > 0


def test_hf_power_fraction_measures_what_it_says():
    t = np.arange(0, 20, 0.01)
    slow = np.sin(2 * np.pi * 0.2 * t)[:, None]
    fast = np.sin(2 * np.pi * 5.0 * t)[:, None]
    assert ex.hf_power_fraction(t, slow, 2.0) < 1e-3
    assert ex.hf_power_fraction(t, fast, 2.0) > 0.99
    with pytest.raises(ValueError, match="few samples"):
        ex.hf_power_fraction(t[:3], slow[:3], 2.0)


def test_bad_switch_time_and_state_raise():
    with pytest.raises(ValueError, match="switch"):
        ex.default_example(t_switch=200.0)
    with pytest.raises(ValueError, match="t_switch"):
        ex.simulate(ex.default_example(), t_final=10.0, t_switch=20.0)
    with pytest.raises(ValueError, match="x0"):
        f4.f4_lateral_plant().plant(x0=np.zeros(4))


@pytest.fixture(scope="module")
def figures():
    example = ex.default_example()
    run = ex.simulate(example, t_final=T_FINAL, t_switch=T_SWITCH)
    return ex.figures_of(example, run, t_switch=T_SWITCH)


def test_adaptation_improves_bank_tracking_and_sideslip(figures):
    bank, slip = figures["bank_rms_deg"], figures["sideslip_rms_deg"]
    peak = figures["sideslip_peak_deg"]
    # the nominal phase is visibly degraded by the uncertainty (measured 2.2 deg bank RMS)
    assert bank["nominal_phase"] > 1.0
    # measured: bank 2.19 -> 0.14 deg, sideslip 1.17 -> 0.11 deg, peak 4.1 -> 1.0 deg; the
    # claim is a large improvement, asserted as at least a factor 4 (2 for the peak)
    assert bank["adaptive_phase"] < 0.25 * bank["nominal_phase"]
    assert slip["adaptive_phase"] < 0.25 * slip["nominal_phase"]
    assert peak["adaptive_phase"] < 0.5 * peak["nominal_phase"]


def test_weights_bounded_without_high_frequency_oscillation(figures):
    # measured max |W_hat| 0.59 and 1.4 % of the de-meaned weight energy above 2 Hz
    assert figures["weights_max_abs"] < 5.0
    assert figures["weights_hf_power_fraction"] < 0.05
    # the surfaces stay inside their +-20 deg (|u| <= 1) without saturating
    assert figures["max_abs_u"] < 1.0
