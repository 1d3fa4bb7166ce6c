"""The per-step bound on the adaptive weights: one outlier sample cannot move them beyond it."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from companion.control.step_bound import bounded_step
from companion.controller_config import load_controller
from companion.core import Commands, FlightController, Measurement

C172P = Path(__file__).parents[2] / "companion" / "designs" / "c172p.toml"


def test_bounded_step_scales_each_column_and_keeps_its_direction():
    W = np.zeros((3, 2))
    W_new = np.array([[3.0, 0.1], [4.0, 0.0], [0.0, 0.1]])
    out = bounded_step(W, W_new, 1.0)
    np.testing.assert_allclose(out[:, 0], [0.6, 0.8, 0.0])     # norm 5 -> 1, same direction
    np.testing.assert_array_equal(out[:, 1], W_new[:, 1])       # inside the bound: unchanged
    inside = W_new * 0.1
    assert bounded_step(W, inside, 1.0) is inside                # nothing bounded: W+ itself
    np.testing.assert_allclose(bounded_step(np.ones(2), np.array([3.0, 1.2]), 0.5), [1.5, 1.2])
    assert bounded_step(W, W_new, None) is W_new


def _weights(law) -> list[np.ndarray]:
    """The law's estimates (copies) from its internals: the compiled kernels' or the
    reference's alike."""
    info = law.internals()
    names = ("W_m_hat", "W_u_hat", "Lambda_hat") if "W_m_hat" in info else ("W_hat",)
    return [np.array(info[name], dtype=float) for name in names]


def _column_change(w0: np.ndarray, w1: np.ndarray) -> float:
    """The largest column norm (entry, for a vector) of the change w1 - w0."""
    d = w1 - w0
    return float(np.abs(d).max() if d.ndim == 1 else np.linalg.norm(d, axis=0).max())


def _largest_steps(law_name: str, max_weight_step: float) -> tuple[float, float]:
    """Largest per-column weight change over a calm 2 s, and at one ATTITUDE sample with a
    rollspeed of 10 rad/s (issue 11 item 2's outlier)."""
    config = load_controller(C172P).with_law(law_name)
    config = replace(config, lateral=replace(config.lateral, max_weight_step=max_weight_step))
    fc = FlightController(config)
    applied = {"aileron": config.trim.aileron, "elevator": config.trim.elevator,
               "rudder": config.trim.rudder, "throttle": config.trim.throttle}
    calm, outlier = 0.0, 0.0
    for k in range(120):
        t = 0.02 * k
        m = Measurement(roll=0.05 * np.sin(t), pitch=0.011, p=0.05 * np.cos(t), q=0.0,
                        r=0.01, airspeed=50.0, altitude=1000.0, climb=0.0, alpha=0.011,
                        beta=0.005 * np.sin(2 * t), applied=applied)
        if k == 100:
            m = replace(m, p=10.0)
        before = _weights(fc.lateral.law)
        applied = fc.step(m, Commands(bank_rad=0.2, airspeed_mps=50.0, altitude_m=1000.0))
        step = max(_column_change(w0, w1)
                   for w0, w1 in zip(before, _weights(fc.lateral.law), strict=True))
        if k < 100:
            calm = max(calm, step)
        else:
            outlier = max(outlier, step)
    return calm, outlier


@pytest.mark.parametrize("law", ["mrac", "cmrac", "ir_mrac", "cg_mrac"])
def test_one_outlier_sample_cannot_move_the_weights_beyond_the_bound(law):
    bound = load_controller(C172P).lateral.max_weight_step
    calm, outlier = _largest_steps(law, bound)
    assert calm < bound             # inactive in calm flight
    assert outlier <= bound * (1 + 1e-12)
    _, unbounded = _largest_steps(law, 100.0)
    assert unbounded > 2 * bound     # the same sample, without the bound, moves them further
