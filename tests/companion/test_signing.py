"""MAVLink 2 signing between the companion and the fake vehicle, two processes over loopback:
with the same key the overrides are accepted; a companion without the key is not obeyed (its
unsigned overrides are rejected and counted by the vehicle)."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "mission" / "scenarios" / "default.toml"


def flight(tmp_path: Path, port: int, companion_key: bool) -> dict[str, int]:
    key = tmp_path / "key.txt"
    key.write_text("correct horse battery staple\n")
    bridge = subprocess.Popen(
        [sys.executable, "-m", "plant_bridge.cli", "--out", f"udpout:127.0.0.1:{port}",
         "--clock", "lockstep", "--armed", "--duration-s", "4",
         # an unsigned companion is never answered: hold only briefly for it
         "--wait-for-companion-s", "15" if companion_key else "3",
         "--lockstep-timeout-s", "0.5", "--signing-key", str(key)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    args = [sys.executable, "-m", "companion.cli", "--connect", f"udpin:127.0.0.1:{port}",
            "--controller", "c172p", "--schedule", str(SCENARIO), "--duration-s", "3.5",
            "--connect-timeout-s", "20", "--engage-now"]
    if companion_key:
        args += ["--signing-key", str(key)]
    companion = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True)
    try:
        _, bridge_err = bridge.communicate(timeout=90)
    finally:
        companion.kill()
        companion.communicate(timeout=30)
    m = re.search(r"counters (\{.*\})", bridge_err)
    assert m, bridge_err
    return json.loads(m.group(1))


@pytest.mark.parametrize("companion_key", [True, False])
def test_signed_link(tmp_path, udp_port, companion_key):
    counters = flight(tmp_path, udp_port, companion_key)
    if companion_key:
        assert counters["overrides_accepted"] > 100  # 3.5 s of frames at 50 Hz, all obeyed
        assert counters["unsigned_rejected"] == 0 and counters["bad_signature"] == 0
    else:
        assert counters["overrides_accepted"] == 0
        assert counters["unsigned_rejected"] > 0
