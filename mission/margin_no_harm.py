"""The "no harm" delay margin of ``mission margin``: the largest actuator delay at which an
adaptive law is never worse than the nominal law flown at the same delay.

The flight: the margin flight (``mission.margin.margin_scenario``) with the default flight's
fault, the aileron effectiveness down to 40 % (SIM_AIL_LOSS 0.6) at half time, where the
before / after metrics split. A delay *holds* when, at that delay, the law's flight never
disengages, is engaged for no fewer frames than the nominal law's (less ``ENGAGED_SLACK``) and
its bank RMS against its reference model is at most ``BEFORE_RATIO`` times the nominal law's
before the fault and at most ``AFTER_RATIO`` times after it (the nominal law's flight at the
same delay, same plant seed). Why engaged against the nominal law's and not "throughout":
over MAVLink the sample gate rejects frames at large delays whatever the law (measured: every
law, the nominal one too, 0.985-0.99 of the frames at 94 ms), and the question here is harm
done by the law. The search (``mission.margin.no_harm_margins``) bisects as the stable
margin's, each step flying the law and the nominal law at each midpoint.
"""

from __future__ import annotations

import math

BEFORE_RATIO, AFTER_RATIO = 1.1, 1.0
ENGAGED_SLACK = 0.005
"""A frame in 200: the gate's rejections differ by chance between two flights."""
FAULT = ("SIM_AIL_LOSS", 0.6)
NO_HARM_CRITERION = (f"no disengagement, engaged as long as the nominal law (-{ENGAGED_SLACK:g}), "
                     f"bank RMS against the reference model <= "
                     f"{BEFORE_RATIO:g}x the nominal law's before the fault and <= "
                     f"{AFTER_RATIO:g}x after it ({FAULT[0]} {FAULT[1]:g} at half time), "
                     "at the same delay")


def no_harm(law_row: dict[str, str], nominal_row: dict[str, str]) -> bool:
    """The criterion on two cases.csv rows of the same delay (module docstring)."""
    try:
        ok = law_row["status"] == "ok" and law_row["disengagements"] == "0" \
            and nominal_row["status"] == "ok" and float(law_row["engaged_fraction"]) \
            >= float(nominal_row["engaged_fraction"]) - ENGAGED_SLACK
        before, after = float(law_row["bank_rms_before_deg"]), float(law_row["bank_rms_after_deg"])
        nb, na = (float(nominal_row["bank_rms_before_deg"]),
                  float(nominal_row["bank_rms_after_deg"]))
    except (KeyError, ValueError):
        return False
    return ok and all(map(math.isfinite, (before, after, nb, na))) \
        and before <= BEFORE_RATIO * nb and after <= AFTER_RATIO * na
