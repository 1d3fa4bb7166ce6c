"""7.4 on the Appendix A models: the table after the corrections varies smoothly with airspeed,
the plant refuses what it cannot represent, and (short version of 7.4.2) CG-MRAC's bank
tracking error and sideslip excursions are the smallest of nominal, MRAC, CMRAC and CG-MRAC,
with the unmatched estimate following the true unmatched term."""

import numpy as np
import pytest

from mission.examples import lateral_lpv as ex
from plant_bridge.thesis_plants import lateral_lpv as lpv

T_SHORT = 22.0  # one full bank cycle (+25 deg at 1 s, -25 deg at 11 s) and the next step at 21 s


def test_corrected_table_varies_smoothly_and_the_printed_one_does_not():
    assert lpv.smoothness_defects(corrected=True) == []
    printed = lpv.smoothness_defects(corrected=False)
    assert any(line.startswith("CAS 35 A[0,3]") for line in printed)
    assert any(line.startswith("CAS 35 A[2,1]") for line in printed)


def test_corrections_are_physically_consistent():
    A, _ = lpv.appendix_a()
    V = np.array(lpv.CAS_MPS, dtype=float)
    # sin(alpha_0) in beta' equals tan(theta_0) in phi' in level flight
    assert np.allclose(A[:, 0, 3], A[:, 2, 1])
    # trim alpha_0 = a / V^2 - b fits 25..36 m/s within 0.003 (3 units of the last digit)
    a = np.polyfit(1.0 / V[1:] ** 2, A[1:, 0, 3], 1)
    assert np.abs(np.polyval(a, 1.0 / V[1:] ** 2) - A[1:, 0, 3]).max() < 3e-3
    # A[0,2] = g / V_true at 2000 m (density ratio 0.8217), within the printed rounding + 0.002
    assert np.abs(A[:, 0, 2] - 9.81 * np.sqrt(0.8217) / V).max() < 7e-3


def test_interpolation_hits_the_table_and_holds_at_the_ends():
    A, B = lpv.appendix_a()
    A27, B27 = lpv.interpolate(27.0)
    assert np.allclose(A27, A[3]) and np.allclose(B27, B[3])
    Am, _ = lpv.interpolate(27.5)
    assert np.allclose(Am, 0.5 * (A[3] + A[4]))
    assert np.allclose(lpv.interpolate(50.0)[0], A[-1])
    with pytest.raises(ValueError, match="finite"):
        lpv.interpolate(float("nan"))


def test_plant_refuses_a_phugoid_outside_the_table_and_bad_x0():
    with pytest.raises(ValueError, match="leaves Appendix A"):
        lpv.lateral_lpv_plant(amplitude_mps=7.0)
    with pytest.raises(ValueError, match="period"):
        lpv.lateral_lpv_plant(period_s=0.0)
    with pytest.raises(ValueError, match="x0"):
        lpv.lateral_lpv_plant().plant(x0=np.zeros(3))
    example = ex.default_example()
    with pytest.raises(ValueError, match="unknown law"):
        ex.simulate(example, "pid")
    with pytest.raises(ValueError, match="t_final"):
        ex.simulate(example, "nominal", t_final=-1.0)


@pytest.fixture(scope="module")
def runs():
    example = ex.default_example()
    return {name: ex.simulate(example, name, t_final=T_SHORT) for name in ex.LAWS}


def test_cg_mrac_tracks_bank_best_and_keeps_sideslip_smallest(runs):
    figs = ex.figures_of(runs)
    assert all(v is None for v in figs["diverged_at_s"].values())
    bank, beta = figs["bank_rms_deg"], figs["sideslip_peak_deg"]
    others = [n for n in ex.LAWS if n != "cg_mrac"]
    # measured over 22 s: bank RMS 0.25 deg (CG-MRAC) against 2.7..15 deg, peak sideslip
    # 0.7 deg against 2.4..7.3 deg. The margins (a third, a half) leave room for changes of
    # the discretization without letting the ordering of 7.4.2 flip.
    assert bank["cg_mrac"] < 0.33 * min(bank[n] for n in others)
    assert beta["cg_mrac"] < 0.5 * min(beta[n] for n in others)
    # the adaptive laws improve on the nominal law (7.4.2: "not acceptable")
    assert bank["mrac"] < bank["nominal"] and bank["cmrac"] < bank["nominal"]


def test_unmatched_estimate_follows_the_true_unmatched_term(runs):
    un = ex.unmatched_figures(runs["cg_mrac"])
    # the sideslip chain carries the large unmatched term (gravity and trim-angle changes with
    # airspeed): measured correlation 0.99, relative RMS error 0.17
    assert un["sideslip_chain"]["correlation"] > 0.9
    assert un["sideslip_chain"]["relative_rms_error"] < 0.4
    # the bank chain's term is ten times smaller; its estimate must still correlate with it
    assert un["bank_chain"]["correlation"] > 0.5
    assert un["bank_chain"]["rms_true"] < 0.2 * un["sideslip_chain"]["rms_true"]
