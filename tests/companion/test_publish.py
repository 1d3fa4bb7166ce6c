"""A frame's internals reach the tlog whole: every published name with its value, the weight
columns, our own sequence, one time stamp; and never the vehicle."""

import numpy as np

from companion.core import Commands
from companion.link import Link
from companion.publish import PUBLISHED, publish
from mission.fly.tlog import tlog_frames, tlog_messages
from mission.pipe import pipe_pair


def _internals() -> dict:
    rng = np.random.default_rng(7)
    out: dict = {"lat.x_r": rng.normal(size=6), "lat.e": rng.normal(size=6),
                 "lat.Delta_hat": rng.normal(size=2), "lat.Delta_f": rng.normal(size=(2, 1)),
                 "lat.W_hat": rng.normal(size=(23, 2))}
    for _, (key, index) in PUBLISHED.items():
        if index is None:
            out[key] = np.float64(rng.normal()) if key.endswith("_ref") else float(rng.normal())
    out["lon.theta_cmd"] = float("nan")  # a non-finite internal is left out
    return out


def test_every_internal_reaches_the_tlog_and_not_the_vehicle(tmp_path):
    vehicle, end = pipe_pair("pub")
    link = Link("pipe", sysid=255, compid=191, tlog_path=tmp_path / "c.tlog", conn=end)
    internals = _internals()
    c = Commands(bank_rad=0.25, sideslip_rad=-0.01, airspeed_mps=51.0, altitude_m=1010.0)
    publish(link, 1230, internals, c, 812.0, 1290.0)
    publish(link, 1250, internals, c, 790.0)
    link.close()
    assert vehicle.recv() == b""  # nothing went to the vehicle
    msgs = [m for _, m in tlog_messages(tmp_path / "c.tlog", None)]
    first = [m for m in msgs if getattr(m, "time_boot_ms", None) == 1230
             or getattr(m, "time_usec", None) == 1230_000]
    named = {m.name: m.value for m in first if m.get_type() == "NAMED_VALUE_FLOAT"}
    f32 = lambda v: float(np.float32(v))  # noqa: E731
    for name, (key, index) in PUBLISHED.items():
        if key == "lon.theta_cmd":
            assert name not in named
            continue
        value = internals[key] if index is None else np.ravel(internals[key])[index]
        assert named[name] == f32(value), name
    assert (named["lat_phi_c"], named["lat_bet_c"], named["lon_V_c"], named["lon_h_c"]) == (
        f32(0.25), f32(-0.01), 51.0, 1010.0)
    assert (named["loop_us"], named["loop_us_ar"], named["engaged"]) == (812.0, 1290.0, 1.0)
    later = {m.name for m in msgs if getattr(m, "time_boot_ms", None) == 1250}
    assert "loop_us" in later and "loop_us_ar" not in later  # no arrival stamp: left out
    arrays = [m for m in first if m.get_type() == "DEBUG_FLOAT_ARRAY"]
    assert [(m.name, m.array_id) for m in arrays] == [("lat_W", 0), ("lat_W", 1)]
    for m in arrays:
        np.testing.assert_array_equal(m.data[:23], internals["lat.W_hat"][:, m.array_id]
                                      .astype(np.float32))
    assert [m.get_seq() for m in msgs] == list(range(len(msgs)))  # our own sequence
    assert {(m.get_srcSystem(), m.get_srcComponent()) for m in msgs} == {(255, 191)}
    data = (tmp_path / "c.tlog").read_bytes()
    stamps = {data[j - 8:j] for j, _, _ in tlog_frames(data)}
    assert len(stamps) <= 2  # one write, one time stamp, per frame
