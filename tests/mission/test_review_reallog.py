"""``mission review`` on a real ArduPlane 4.2.3 DataFlash log (omnibusf4pro, MANUAL, GPS,
EKF3) whose last record is cut, as real logs end when power goes: reviewed by default, saying
what was cut, with the values pymavlink's DFReader reads. Real data (LGPL-3.0, from
PyFlightCoach/FlightData), kept beside the clone in ``../shared/reallogs``, never copied here."""

from __future__ import annotations

import json

import numpy as np
import pytest
from review_helpers import browser_page, mission_main, real_log

from mission.review.dataflash import read_dataflash
from mission.review.logs import read_log

NAME = "arduplane_pilot_0004.bin"
COMPLETE = 34960  # records before the cut (README of ../shared/reallogs)
CUT_AT = 1429501


@pytest.fixture(scope="module")
def reviewed(tmp_path_factory):
    path = real_log(NAME)
    out = tmp_path_factory.mktemp("reallog") / "out"
    assert mission_main(["review", str(path), "--out", str(out)]) == 0
    return path, out, json.loads((out / "results.json").read_text())["logs"][0]


def test_truncated_real_log_reviewed_by_default(reviewed):
    path, _, res = reviewed
    size = path.stat().st_size
    (cut,) = [w for w in res["warnings"] if w.startswith("truncated")]
    assert f"at byte {CUT_AT} of {size}" in cut and f"last {size - CUT_AT} bytes" in cut
    assert f"the {COMPLETE} complete records" in cut
    assert sum(res["messages"].values()) == COMPLETE
    assert res["vehicle"] == "ArduPlane"
    assert [s["mode"] for s in res["segments"]] == ["MANUAL"]
    assert res["parameters"] > 1000


def test_real_log_values_are_dfreaders(reviewed):
    from pymavlink import DFReader

    path, _, _ = reviewed
    df = read_dataflash(path)
    conn = DFReader.DFReader_binary(str(path))
    roll, gps = [], []
    while (m := conn.recv_match(type=["ATT", "GPS"])) is not None:
        (roll if m.get_type() == "ATT" else gps).append(
            m.Roll if m.get_type() == "ATT" else (m.Lat, m.Lng))
    assert np.array_equal(df.tables["ATT"]["Roll"], np.asarray(roll))
    assert np.array_equal(np.c_[df.tables["GPS"]["Lat"], df.tables["GPS"]["Lng"]],
                          np.asarray(gps))
    log = read_log(path)
    assert log.get("lat") is not None and log.params["SYSID_THISMAV"] >= 1


def test_real_log_report_in_a_browser(reviewed):
    _, out, res = reviewed
    with browser_page(out / "report.html") as (tab, errors, requests):
        assert errors == [] and [u for u in requests if not u.startswith("file:")] == []
        assert tab.locator("#log0-params tr.row").count() == res["parameters"]
        assert "Track (north/east from the first fix)" in tab.inner_text("body")
