"""The actuator delay identified from the lateral model (``companion.actuator_delay``) on a
simulated linear aircraft (the shipped c172p design's A_p, B_p) flown in closed loop: known
delays recovered, an aileron effectiveness loss not biasing them, low excitation refused."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import companion.controller_config
from companion import actuator_delay
from companion.actuator_delay import GRID_S, MIN_AILERON_VAR, ActuatorDelayEstimator
from companion.controller_config import load_controller

DESIGN = Path(companion.controller_config.__file__).parent / "designs" / "c172p.toml"
RATE_HZ = 50.0
NOISE_DPS = 0.01  # rate gyro noise, deg/s (1 sigma per frame)
SUB = 40  # integration substeps per frame (0.5 ms): delays resolved to 0.5 ms


@pytest.fixture(scope="module")
def model():
    lat = load_controller(DESIGN).lateral
    return lat.A_p, lat.B_p


def fly(A_p, B_p, delay_s: float, duration_s: float, bank_deg: float, *,
        effectiveness: float = 1.0, seed: int = 0, noise_dps: float = NOISE_DPS):
    """Frames (t, x_p, reported input) of the linear lateral model with the servo command
    reaching the plant ``delay_s`` late, a bank P-D loop flying +-``bank_deg`` steps every 5 s,
    gyro noise ``noise_dps`` and the reports quantized to PWM steps (1/400)."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / RATE_HZ
    h = dt / SUB
    lag = int(round(delay_s / h))
    B = B_p.copy()
    B[:, 0] *= effectiveness
    x = np.zeros(4)
    queue = [np.zeros(2)] * (lag + 1)
    command = np.zeros(2)
    frames = []
    for k in range(int(duration_s * RATE_HZ) + 1):
        t = k * dt
        measured = x + np.array([0.0, 1.0, 1.0, 0.0]) * rng.normal(0, math.radians(noise_dps), 4)
        frames.append((t, measured, command.copy()))  # the report: held over the last frame
        target = math.radians(bank_deg) * (1 if int(t // 5.0) % 2 else -1)
        command = np.round(np.array([0.8 * (target - x[3]) - 0.3 * x[1], 0.5 * x[0] + 0.2 * x[2]])
                           * 400) / 400
        for _ in range(SUB):
            queue.append(command)
            u = queue.pop(0)
            x = x + h * (A_p @ x + B @ u)
    return frames


def estimate(A_p, B_p, frames):
    est = ActuatorDelayEstimator(A_p, B_p, RATE_HZ)
    for t, x, u in frames:
        est.add(t, x, u)
    return est


@pytest.mark.parametrize("delay_s, effectiveness", [
    (0.0, 1.0), (0.03, 1.0), (0.0333, 1.0), (0.05, 0.4), (0.07, 1.0), (0.13, 0.4)])
def test_known_delays_are_recovered(model, delay_s, effectiveness):
    est = estimate(*model, fly(*model, delay_s, 30.0, 20.0, effectiveness=effectiveness))
    assert est.ready
    # the grid is 5 ms: the nearest point or the next
    assert abs(est.estimate_s - delay_s) <= GRID_S, (est.estimate_s, est.last)
    assert 0.0 < est.confidence <= 1.0


@pytest.mark.parametrize("delay_s", [0.0117, 0.0433, 0.0683, 0.1017])
def test_delays_between_the_grid_points_are_resolved_within_a_millisecond(model, delay_s):
    # off the 5 ms grid (the fake vehicle's 120 Hz steps: 4/120 s + one step is 41.7 ms):
    # the least cost between grid points, not the nearest point (up to 2.5 ms off)
    est = estimate(*model, fly(*model, delay_s, 30.0, 20.0))
    assert est.ready and abs(est.estimate_s - delay_s) <= 0.001, (est.estimate_s, est.last)


def test_low_excitation_stays_not_ready(model):
    # +-0.5 deg of bank steps: the aileron moves a few PWM steps, below the excitation
    # requirement; without gyro noise the fit is otherwise clean (so the requirement is what
    # refuses it), with noise the model explains little as well
    for noise in (0.0, NOISE_DPS):
        est = estimate(*model, fly(*model, 0.04, 30.0, 0.5, noise_dps=noise))
        assert est.last is not None and not est.last.accepted  # windows were evaluated
        assert est.last.aileron_var < MIN_AILERON_VAR
        assert not est.ready and est.estimate_s is None


def test_missing_samples_and_late_reports_are_placed_by_their_time_stamps(model):
    frames = fly(*model, 0.05, 30.0, 20.0, seed=3)
    est = ActuatorDelayEstimator(*model, RATE_HZ)
    rng = np.random.default_rng(4)
    late = []
    for t, x, u in frames:
        if rng.random() < 0.02:
            continue  # a lost frame
        est.add_sideslip(t, x[0])
        est.add_state(t, x[1], x[2], x[3])
        late.append((t, u))
        if rng.random() < 0.7:  # the input report often arrives a frame late
            for t_u, u_late in late:
                est.add_input(t_u, *u_late)
            late = []
        est.update()
    assert est.ready and abs(est.estimate_s - 0.05) <= GRID_S


def test_a_restarted_clock_starts_over(model):
    est = estimate(*model, fly(*model, 0.05, 30.0, 20.0))
    assert est.ready
    est.add_state(0.0, 0.0, 0.0, 0.0)  # the vehicle's clock back at 0
    assert not est.ready


def test_an_evaluation_is_split_over_two_frames_with_the_whole_evaluations_results(model):
    # the loop runs the fit after a frame's override: at most one row's fit per frame, and
    # every window, estimate and confidence exactly those of the whole evaluation
    frames = fly(*model, 0.04, 30.0, 20.0)
    fits = []  # per frame: the rows of the model fitted
    real_fit = actuator_delay.row_cost

    def counting(*args):
        fits[-1] += 1
        return real_fit(*args)

    est, whole = ActuatorDelayEstimator(*model, RATE_HZ), ActuatorDelayEstimator(*model, RATE_HZ)
    evaluated = 0
    for t, x, u in frames:
        for e in (est, whole):
            e.add_sideslip(t, float(x[0]))
            e.add_state(t, float(x[1]), float(x[2]), float(x[3]))
            e.add_input(t, float(u[0]), float(u[1]))
        due = est._newest >= est._next_eval
        fits.append(0)
        actuator_delay.row_cost = counting
        try:
            window = est.update()
        finally:
            actuator_delay.row_cost = real_fit
        # the reference: no first slice on the frame before (updated at the evaluations only)
        if due:
            assert window == whole.update()
            evaluated += window is not None
    assert evaluated > 30 and max(fits) == 1
    assert est.ready and (est.estimate_s, est.confidence) == (whole.estimate_s, whole.confidence)


def test_a_sample_arriving_between_the_slices_is_in_the_evaluation(model):
    # a late sample of the window, after its first slice: the evaluation is the whole one of
    # the samples as they are then
    frames = fly(*model, 0.05, 30.0, 20.0, seed=5)
    est, whole = ActuatorDelayEstimator(*model, RATE_HZ), ActuatorDelayEstimator(*model, RATE_HZ)
    changed = 0
    for k, (t, x, u) in enumerate(frames):
        for e in (est, whole):
            e.add_sideslip(t, float(x[0]))
            e.add_state(t, float(x[1]), float(x[2]), float(x[3]))
            e.add_input(t, float(u[0]), float(u[1]))
        due = est._newest >= est._next_eval
        if due and est._sliced is not None:
            t_late, x_late, _ = frames[k - 10]  # a report of the window, late and different
            for e in (est, whole):
                e.add_sideslip(t_late, float(x_late[0]) + 0.01)
            changed += 1
        window = est.update()
        if due:
            assert window == whole.update()
    assert changed > 30
