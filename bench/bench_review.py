"""``mission review`` of a long DataFlash log: a synthetic 1-hour ArduPlane-like .bin of about
100 MB (16 message types at 50 Hz, GPS at 5 Hz, ~3.2 M records), written here with numpy in
the DataFlash format (FMT records, then 0xA3 0x95 type fields, little-endian), then reviewed
as a user would (``mission review LOG --out DIR``). Printed: the log's size and records, the
wall time to read it, the wall time of the whole review (read, segments, metrics, report),
the peak resident memory of the process and the report's size (issue target: under a minute
here; printed, never asserted).

    .venv/bin/python bench/bench_review.py [HOURS]
    .venv/bin/pytest bench/bench_review.py --benchmark-enable -s
"""

from __future__ import annotations

import resource
import struct
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RATE_HZ = 50
GPS_EVERY = 10
LETTER = {"Q": "<u8", "f": "<f4", "c": "<i2", "C": "<u2", "H": "<u2", "B": "u1", "L": "<i4",
          "Z": "S64", "N": "S16", "M": "u1"}
PID = ("QffffffffB", "TimeUS,Tar,Act,Err,P,I,D,FF,Dmod,Flags")
EKF = ("QBfffffffffffff", "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ")
IMU = ("QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
FAST = {  # name: (format, columns), every frame
    "ATT": ("QccccCC", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw"),
    "IMU": IMU, "IMU2": IMU,
    "AOA": ("Qff", "TimeUS,AOA,SSA"),
    "CTUN": ("Qccccfff", "TimeUS,NavRoll,Roll,NavPitch,Pitch,ThO,RdrOut,As"),
    "TECS": ("Qffff", "TimeUS,h,hdem,sp,spdem"),
    "RCOU": ("QHHHHHHHHHHHHHH", "TimeUS," + ",".join(f"C{i}" for i in range(1, 15))),
    "BARO": ("QBff", "TimeUS,I,Alt,Press"),
    "ARSP": ("QBff", "TimeUS,I,Airspeed,DiffPress"),
    "MAG": ("QBfff", "TimeUS,I,MagX,MagY,MagZ"),
    "XKF1": EKF, "XKF2": EKF, "PIDR": PID, "PIDP": PID, "PIDY": PID, "PIDS": PID,
}
GPS = ("QBBLLf", "TimeUS,I,Status,Lat,Lng,Alt")


def _dtype(fmt: str, cols: str) -> np.dtype:
    return np.dtype([("head", "S3")] + [(c, LETTER[f]) for f, c in
                                        zip(fmt, cols.split(","), strict=True)])


def _fmt_record(mtype: int, name: str, fmt: str, cols: str) -> bytes:
    length = _dtype(fmt, cols).itemsize
    return b"\xa3\x95\x80" + struct.pack("<BB4s16s64s", mtype, length, name.encode(),
                                         fmt.encode(), cols.encode())


def write_log(path: Path, hours: float = 1.0, block_s: float = 60.0) -> tuple[int, int]:
    """The log, written a minute at a time (memory bounded): (bytes, records)."""
    types = {name: 129 + i for i, name in enumerate([*FAST, "GPS", "PARM", "MSG", "MODE"])}
    frame = np.dtype([(name, _dtype(*FAST[name])) for name in FAST])
    chunk = np.dtype([("frames", frame, (GPS_EVERY,)), ("gps", _dtype(*GPS))])
    records = 0
    with open(path, "wb") as fh:
        for name, (fmt, cols) in {**FAST, "GPS": GPS, "PARM": ("QNf", "TimeUS,Name,Value"),
                                  "MSG": ("QZ", "TimeUS,Message"),
                                  "MODE": ("QMB", "TimeUS,Mode,ModeNum")}.items():
            fh.write(_fmt_record(types[name], name, fmt, cols))
            records += 1
        for n, (fn, trim) in enumerate(((4, 1500), (19, 1500), (70, 1000), (21, 1500)), 1):
            for key, value in (("FUNCTION", fn), ("MIN", 1000), ("MAX", 2000), ("TRIM", trim)):
                fh.write(bytes([0xA3, 0x95, types["PARM"]]) + struct.pack(
                    "<Q16sf", 1000, f"SERVO{n}_{key}".encode(), value))
                records += 1
        fh.write(bytes([0xA3, 0x95, types["MSG"]]) + struct.pack(
            "<Q64s", 1000, b"ArduPlane V4.5.0 (synthetic bench log)"))
        fh.write(bytes([0xA3, 0x95, types["MODE"]]) + struct.pack("<QBB", 2000, 5, 5))
        records += 2
        total = int(hours * 3600 * RATE_HZ) // GPS_EVERY
        per_block = int(block_s * RATE_HZ) // GPS_EVERY
        rng = np.random.default_rng(1)
        for start in range(0, total, per_block):
            n = min(per_block, total - start)
            a = np.zeros(n, chunk)
            k = (start * GPS_EVERY + np.arange(n * GPS_EVERY)).reshape(n, GPS_EVERY)
            t = k / RATE_HZ + 0.01
            us = (t * 1e6).astype(np.uint64)
            f = a["frames"]
            for name in FAST:
                f[name]["head"] = bytes([0xA3, 0x95, types[name]])
                f[name]["TimeUS"] = us
                for col in FAST[name][1].split(",")[1:]:
                    kind = f[name][col].dtype.kind
                    if kind == "f":
                        f[name][col] = np.sin(0.1 * t + len(col)) + 0.01 * rng.standard_normal(
                            t.shape)
            bank = 30.0 * np.sign(np.sin(2 * np.pi * t / 30.0))
            f["ATT"]["DesRoll"] = np.round(bank * 100)
            f["ATT"]["Roll"] = np.round((bank + np.sin(1.3 * t)) * 100)
            f["CTUN"]["As"] = 25.0 + np.sin(0.05 * t)
            f["TECS"]["h"] = 100.0 + 5.0 * np.sin(0.01 * t)
            for i in range(1, 15):
                f["RCOU"][f"C{i}"] = 1500 + (400 * np.sin(0.7 * t + i)).astype(np.int16)
            g = a["gps"]
            g["head"] = bytes([0xA3, 0x95, types["GPS"]])
            g["TimeUS"] = us[:, 0]
            g["Status"] = 3
            g["Lat"] = np.round((47.3977 + 0.002 * np.sin(t[:, 0] / 60.0)) * 1e7)
            g["Lng"] = np.round((8.5456 + 0.002 * np.cos(t[:, 0] / 60.0)) * 1e7)
            g["Alt"] = 100.0
            fh.write(a.tobytes())
            records += n * (GPS_EVERY * len(FAST) + 1)
    return path.stat().st_size, records


def measure(hours: float = 1.0) -> dict[str, float]:
    from mission.cli import main
    from mission.review.logs import read_log

    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "long.bin"
        t0 = time.perf_counter()
        size, records = write_log(log, hours)
        written = time.perf_counter() - t0
        t0 = time.perf_counter()
        read_log(log)
        read_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        assert main(["review", str(log), "--out", str(Path(tmp) / "out")]) == 0
        review_s = time.perf_counter() - t0
        report_mb = (Path(tmp) / "out" / "report.html").stat().st_size / 1e6
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"hours": hours, "log_mb": round(size / 1e6, 1), "records": records,
            "write_s": round(written, 1), "read_s": round(read_s, 1),
            "review_s": round(review_s, 1), "peak_rss_mb": round(peak_mb), "report_mb":
            round(report_mb, 1)}


def _print(r: dict[str, float]) -> None:
    print(f"{r['hours']:g} h DataFlash log: {r['log_mb']} MB, {r['records']} records "
          f"(written in {r['write_s']} s)")
    print(f"read: {r['read_s']} s; whole review (read, segments, metrics, report): "
          f"{r['review_s']} s; peak RSS {r['peak_rss_mb']} MB; report {r['report_mb']} MB")


def test_bench_review(benchmark):  # noqa: ANN001 - pytest-benchmark fixture
    result = benchmark.pedantic(measure, rounds=1, iterations=1)
    _print(result)
    benchmark.extra_info.update(result)


if __name__ == "__main__":
    _print(measure(float(sys.argv[1]) if len(sys.argv) > 1 else 1.0))
