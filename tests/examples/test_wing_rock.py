"""Section 3.4's claims on the wing rock, short versions of what ``mission reproduce`` runs
(same simulate/judge code, 40 s runs ending on a half period of the square-wave command)."""

from __future__ import annotations

import numpy as np
import pytest

from mission.examples import wing_rock as ex

RUN_S = 40.0


@pytest.fixture(scope="module")
def no_delay() -> dict[str, ex.Run]:
    return {name: ex.simulate(name, RUN_S) for name in ex.LAWS}


def test_no_delay_ir_mrac_tracks_and_identifies_weights(no_delay) -> None:
    ir = no_delay["ir_mrac"]
    # tracking error over the last 10 s (one +-1 rad step included): below 0.01, i.e. 1% of the
    # command (measured ~0.005: the 100 Hz sample-and-hold of the cancellation)
    assert ir.tracking_rms(10.0) < 0.01
    assert np.linalg.norm(ir.e[-1]) < 1e-3  # settled 10 s after the last step (measured 1e-5)
    # Fig 3.5: weights within 5% norm error (measured 4e-4 at 40 s), and better than MRAC's and
    # CMRAC's, which track but do not identify (measured ~0.66 both)
    assert ir.weight_error_rel() < 0.05
    assert ir.weight_error_rel() < 0.5 * no_delay["mrac"].weight_error_rel()
    assert ir.weight_error_rel() < 0.5 * no_delay["cmrac"].weight_error_rel()
    assert ir.tracking_rms() < min(no_delay["mrac"].tracking_rms(),
                                   no_delay["cmrac"].tracking_rms())


def test_no_delay_nominal_does_not_track(no_delay) -> None:
    # Fig 3.2: the uncertainty is left uncancelled; error RMS ~0.37 against ~0.005 adaptive
    assert no_delay["nominal"].tracking_rms(10.0) > 0.2
    assert no_delay["nominal"].tracking_rms() > 10.0 * no_delay["ir_mrac"].tracking_rms()


def test_delay_margin_ordering_and_fig_3_6() -> None:
    """Bracketing instead of bisecting (reproduce bisects: ~0.11 / 0.25 / 0.30 s).

    MRAC unstable at 0.15 s while CMRAC is stable there: margin(MRAC) < 0.15 <= margin(CMRAC).
    At 0.28 s (Fig 3.6) MRAC and CMRAC diverge, IR-MRAC settles and tracks:
    margin(CMRAC) < 0.28 <= margin(IR-MRAC), and margin(IR) >= 0.28 > 1.8 * 0.15 > 1.8 *
    margin(MRAC) (a single stable-to-unstable transition in td assumed, as in the bisection)."""
    verdict = {}
    for name, td in (("mrac", 0.15), ("cmrac", 0.15), ("mrac", 0.28), ("cmrac", 0.28),
                     ("ir_mrac", 0.28)):
        run = ex.simulate(name, RUN_S, td)
        verdict[name, td] = (ex.judge(run), run)
    assert not verdict["mrac", 0.15][0][0], verdict["mrac", 0.15][0]
    assert verdict["cmrac", 0.15][0][0], verdict["cmrac", 0.15][0]
    assert 0.28 > 1.8 * 0.15
    # Fig 3.6: both diverge outright (|x| beyond 10), not only fail to settle
    assert verdict["mrac", 0.28][1].diverged, verdict["mrac", 0.28][0]
    assert verdict["cmrac", 0.28][1].diverged, verdict["cmrac", 0.28][0]
    (ir_ok, why), ir = verdict["ir_mrac", 0.28]
    assert ir_ok, why
    # bounded and tracking: the 0.28 s delay makes each step overshoot (measured: roll angle
    # 1.24x and roll rate 2.1x the reference model's peaks), nothing like the divergence of
    # the others; the error settles between steps (settled error < 0.05, measured 0.013)
    peak_r = np.abs(ir.x_r).max(axis=0)
    assert np.abs(ir.x[:, 0]).max() < 1.5 * peak_r[0]
    assert np.abs(ir.x[:, 1]).max() < 2.5 * peak_r[1]
    assert ir.tracking_rms(ex.SETTLE_WINDOW_S) < ex.SETTLED_ERROR_MAX
