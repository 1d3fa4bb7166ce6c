"""``mission review`` on an ArduPilot DataFlash .bin. No real ArduPilot log can be had here, so
the log is written by the test from the documented DataFlash format (FMT records, then ATT,
IMU, AOA, CTUN, TECS, RCOU, MODE, MSG, PARM, ARM with ArduPlane's names and units): a MANUAL
then FBWA flight in which the aileron oscillates at 1.9 Hz in FBWA only and the rudder sits on
its stop for a quarter of FBWA."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from review_helpers import DataFlashWriter, mission_main

from mission.review.analysis import review
from mission.review.dataflash import read_dataflash
from mission.review.logs import read_log
from mission.review.plots import local_track
from mission.review.segments import segment_flight

RATE_HZ, T_FBWA, T_END = 50.0, 8.0, 20.0
OSC_HZ = 1.9
LAT0, LON0, GROUND_MPS, EARTH_R = 47.3977, 8.5456, 25.0, 6371008.8


def write_bin(path):
    w = DataFlashWriter()
    w.fmt("PARM", "QNff", "TimeUS,Name,Value,Default")
    w.fmt("MSG", "QZ", "TimeUS,Message")
    w.fmt("MODE", "QMBB", "TimeUS,Mode,ModeNum,Rsn")
    w.fmt("ARM", "QB", "TimeUS,ArmState")
    w.fmt("ATT", "QccccCC", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw")
    w.fmt("IMU", "QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    w.fmt("AOA", "Qff", "TimeUS,AOA,SSA")
    w.fmt("CTUN", "Qccccfff", "TimeUS,NavRoll,Roll,NavPitch,Pitch,ThO,RdrOut,As")
    w.fmt("TECS", "Qffff", "TimeUS,h,hdem,sp,spdem")
    w.fmt("RCOU", "QHHHH", "TimeUS,C1,C2,C3,C4")
    w.fmt("GPS", "QBBLLf", "TimeUS,I,Status,Lat,Lng,Alt")
    w.write("MSG", TimeUS=1000, Message="ArduPlane V4.5.0 (synthetic)")
    for n, (fn, lo, hi) in enumerate(((4, 1000, 2000), (19, 1100, 1900), (70, 1000, 2000),
                                      (21, 1100, 1900)), start=1):
        for name, value, default in ((f"SERVO{n}_FUNCTION", fn, fn), (f"SERVO{n}_MIN", lo, 1100),
                                     (f"SERVO{n}_MAX", hi, 1900),
                                     (f"SERVO{n}_TRIM", lo if fn == 70 else 1500, 1500)):
            w.write("PARM", TimeUS=2000, Name=name, Value=value, Default=default)
    w.write("MODE", TimeUS=3000, Mode=0, ModeNum=0, Rsn=1)
    w.write("ARM", TimeUS=4000, ArmState=1)
    rng = np.random.default_rng(7)
    for k in range(int(T_END * RATE_HZ)):
        t = 0.01 + k / RATE_HZ
        us = int(t * 1e6)
        if abs(t - T_FBWA) < 0.5 / RATE_HZ:
            w.write("MODE", TimeUS=us, Mode=5, ModeNum=5, Rsn=2)
        fbwa = t >= T_FBWA
        des = 20.0 if 3.0 <= t < 13.0 else 0.0
        osc = 0.3 * math.sin(2 * math.pi * OSC_HZ * t) if fbwa else 0.0
        roll = des * (1 - math.exp(-max(t - 3.0, 0.0) / 0.5)) if t < 13.0 else \
            20.0 * math.exp(-(t - 13.0) / 0.5)
        roll += 2.0 * osc + 0.05 * rng.standard_normal()
        w.write("ATT", TimeUS=us, DesRoll=des, Roll=roll, DesPitch=2.0, Pitch=2.0, DesYaw=0.0,
                Yaw=10.0)
        p = math.radians(2.0 * 0.3 * 2 * math.pi * OSC_HZ * math.cos(
            2 * math.pi * OSC_HZ * t)) if fbwa else 0.0
        w.write("IMU", TimeUS=us, I=0, GyrX=p + 0.002 * rng.standard_normal(),
                GyrY=0.002 * rng.standard_normal(), GyrZ=0.002 * rng.standard_normal(),
                AccX=0.0, AccY=0.0, AccZ=-9.81)
        w.write("AOA", TimeUS=us, AOA=3.0, SSA=0.5 * math.sin(0.3 * t))
        if k % 10 == 0:  # 5 Hz GPS flying east at GROUND_MPS
            w.write("GPS", TimeUS=us, I=0, Status=3, Lat=LAT0, Alt=100.0,
                    Lng=LON0 + math.degrees(GROUND_MPS * t / (EARTH_R * math.cos(
                        math.radians(LAT0)))))
        w.write("CTUN", TimeUS=us, NavRoll=des, Roll=roll, NavPitch=2.0, Pitch=2.0, ThO=60.0,
                RdrOut=0.0, As=25.0 + 0.2 * math.sin(0.5 * t))
        w.write("TECS", TimeUS=us, h=100.0 + 0.5 * math.sin(0.2 * t), hdem=100.0, sp=25.0,
                spdem=25.0)
        rudder_stop = fbwa and t >= T_END - (T_END - T_FBWA) / 4  # the last quarter of FBWA
        w.write("RCOU", TimeUS=us, C1=1500 + int(400 * osc / 0.3 * 0.5) if fbwa else 1500
                + int(20 * rng.standard_normal()), C2=1450, C3=1600,
                C4=1900 if rudder_stop else 1500)
    w.write("MSG", TimeUS=int(T_END * 1e6), Message="synthetic end")
    return w.save(path)


@pytest.fixture(scope="module")
def binlog(tmp_path_factory):
    return write_bin(tmp_path_factory.mktemp("review_bin") / "synthetic.bin")


def test_bin_segments_by_mode(binlog):
    log = read_log(binlog)
    assert log.kind == "bin" and log.vehicle == "ArduPlane"
    segs = segment_flight(log)
    assert [s.mode for s in segs] == ["MANUAL", "FBWA"]
    assert segs[1].t0 == pytest.approx(T_FBWA, abs=1.5 / RATE_HZ)
    assert not any(s.engaged for s in segs)  # no companion in an ArduPilot log


def test_bin_metrics_name_the_oscillation_and_the_saturation(binlog):
    # the metrics alone (the comparison test in test_review_mavproxy renders this log)
    log = read_log(binlog)
    manual, fbwa = review(log, segment_flight(log)).metrics
    # the 1.9 Hz aileron and roll-rate oscillation is named in FBWA, and only there
    assert "aileron 1.9 Hz" in fbwa["oscillation"]["named_peaks"]
    assert "roll rate 1.9 Hz" in fbwa["oscillation"]["named_peaks"]
    assert fbwa["oscillation"]["signals"]["aileron"]["peak_hz"] == pytest.approx(OSC_HZ, abs=0.05)
    assert manual["oscillation"]["named_peaks"] == []
    # the rudder sits at SERVO4_MAX for the last quarter of FBWA (one frame of tolerance)
    assert fbwa["surfaces"]["rudder"]["saturated_pct"] == pytest.approx(25.0, abs=0.5)
    assert manual["surfaces"]["rudder"]["saturated_pct"] == 0.0
    # bank against the autopilot's demand (ATT.DesRoll / CTUN.NavRoll): a 0.5 s lag on 20 deg
    # steps plus noise gives a few degrees RMS in MANUAL; FBWA adds the 0.6 deg oscillation
    assert manual["reference"]["bank"] == "autopilot demand"
    assert 1.0 < manual["tracking"]["bank_rms_deg"] < 6.0
    assert fbwa["tracking"]["airspeed_rms_mps"] == pytest.approx(0.2 / math.sqrt(2), rel=0.2)
    assert fbwa["tracking"]["altitude_rms_m"] == pytest.approx(0.5 / math.sqrt(2), rel=0.3)
    assert fbwa["frames"]["rate_hz"] == pytest.approx(RATE_HZ, rel=0.01)
    assert "adaptation" not in fbwa and "loop_us" not in fbwa["frames"]


def test_truncated_bin_reviewed_by_default(binlog, tmp_path, capsys):
    cut = tmp_path / "cut.bin"
    cut.write_bytes(binlog.read_bytes()[:-7])
    assert mission_main(["review", str(cut), "--out", str(tmp_path / "o")]) == 0
    res = json.loads((tmp_path / "o" / "results.json").read_text())
    assert any("the last" in w and "bytes were cut" in w for w in res["logs"][0]["warnings"])
    log = read_log(cut)
    assert log.t_end == pytest.approx(T_END - 0.01 + 0.01 - 1 / RATE_HZ, abs=0.05)
    capsys.readouterr()
    assert mission_main(["review", str(cut), "--refuse-truncated", "--out",
                         str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cut.bin" in err[0] and "truncated" in err[0]
    assert err[0].startswith("mission review: ")
    assert not (tmp_path / "p").exists()


def test_vectorised_reader_equals_pymavlink(binlog):
    """Every field of every record as pymavlink's DFReader decodes it."""
    from pymavlink import DFReader

    df = read_dataflash(binlog)
    conn = DFReader.DFReader_binary(str(binlog))
    seen: dict[str, int] = {}
    while (m := conn.recv_match()) is not None:
        name = m.get_type()
        if name == "FMT":
            continue
        i = seen.get(name, 0)
        seen[name] = i + 1
        for col, v in m.to_dict().items():
            if col != "mavpackettype":
                assert df.tables[name][col][i] == v, (name, col, i)
    assert {k: v for k, v in df.counts.items() if k != "FMT"} == seen


def test_saturation_parameters_and_track(binlog, tmp_path):
    out = tmp_path / "o"
    assert mission_main(["review", str(binlog), "--out", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())["logs"][0]
    # the rudder on its stop for a quarter of FBWA: above the 10 % bound, named
    assert any("segment 1" in w and "rudder saturated 25%" in w for w in res["warnings"])
    assert not any("segment 0" in w and "saturated" in w for w in res["warnings"])
    log = read_log(binlog)
    # SERVO1_MIN 1000 and SERVO1_MAX 2000 and SERVO3_MIN 1000 differ from the logged defaults
    differ = {k for k, v in log.params.items() if log.param_defaults.get(k) != v}
    assert differ == {"SERVO1_MIN", "SERVO1_MAX", "SERVO3_MIN", "SERVO3_MAX", "SERVO3_TRIM"}
    t, north, east = local_track(log)
    assert np.max(np.abs(north)) < 0.05  # due east: no northing
    assert east[-1] == pytest.approx(GROUND_MPS * (t[-1] - t[0]), rel=1e-4)
    page = (out / "report.html").read_text()
    assert "Track (north/east from the first fix)" in page and "differs" in page


