"""An impaired lockstep flight repeats exactly (issue 12 item 5: "seeded so lockstep stays
deterministic"): the poor link (40 ms +- 20 ms and 2 % loss each way, 30 ms of actuator delay
not told) flown twice as `mission fly` flies it, two processes over loopback UDP, with an
adapting law: the plant's truth logs are equal row by row, whatever the wall timing of the
frame-0 hold, of the companion's reads of frames the jitter bunched, and of its heartbeats."""

from pathlib import Path

import pytest

from mission.fly.udp import Flight
from mission.scenario import load_scenario

POOR_LINK = Path(__file__).resolve().parents[2] / "mission" / "scenarios" / "poor_link.toml"


def short_poor_link(tmp_path: Path) -> Path:
    """The shipped poor link cut to 12 s: a 30 deg step at 4 s, the aileron fault at 8 s."""
    text = POOR_LINK.read_text()
    for old, new in (("duration_s = 240.0", "duration_s = 12.0"),
                     ("fault_t_s = 90.0", "fault_t_s = 8.0"),
                     ("airspeed_step = [45.0, 75.0]", "airspeed_step = [0.0, 1.0]"),
                     ("altitude_step = [165.0, 195.0]", "altitude_step = [1.0, 2.0]"),
                     ("t_s = 15.0\nbank_deg = 30.0", "t_s = 4.0\nbank_deg = 30.0"),
                     ('t_s = 90.0\nname = "SIM_AIL_LOSS"', 't_s = 8.0\nname = "SIM_AIL_LOSS"')):
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / "poor_link_12s.toml"
    path.write_text(text)
    return path


@pytest.mark.slow
def test_two_impaired_lockstep_flights_have_equal_truth_logs(tmp_path):
    scn = load_scenario(short_poor_link(tmp_path))
    logs = []
    for run in ("a", "b"):
        with Flight(scn, "mrac", tmp_path / run) as f:
            f.wait(120)
        logs.append(f.truth_log.read_text().splitlines())
    a, b = logs
    assert len(a) == len(b) == 1 + 600, (len(a), len(b))
    first = next((i for i, (x, y) in enumerate(zip(a, b, strict=True)) if x != y), None)
    assert first is None, f"the flights part at row {first}:\n{a[first]}\n{b[first]}"
    # the commands reached the plant: it turned (an empty flight would repeat too)
    header = a[0].split(",")
    roll = [abs(float(row.split(",")[header.index("roll_rad")])) for row in a[1:]]
    assert max(roll) > 0.4
