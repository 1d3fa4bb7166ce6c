"""``mission margin --write``: each law's margins, on both criteria, into the controller file's
``[margins]`` (``companion.gain_bands``), where the companion's margin gate reads them.

Only margins measured with the delay told (``--input-delay match``) are written: the gate
acts on the measured delay, which the companion then also feeds its laws (and by which it
picks its ``[[delay_bands]]``), so the margin it needs is the told one. A law that failed at
the search's lower bound is written with 0 (the gate then acts at any delay); one that held
at the upper bound with the upper bound (a lower bound of its margin).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from companion.config import ConfigError
from companion.controller_config import load_controller, save_controller
from companion.gain_bands import LawMargin

from .design_delay import file_header


def _value(report: dict, key: str, law: str) -> float | None:
    margins = report.get(key) or {}
    if law not in margins:
        return None
    value = margins[law]
    return 0.0 if value is None else float(value)


def write_margins(report: dict, controller: Path) -> dict[str, LawMargin]:
    """Merge the report's margins into ``controller`` (its header comments kept)."""
    if not report.get("input_delay_matched"):
        raise ConfigError("--write", "input_delay", "--input-delay match (the gate acts on "
                          "the measured delay, which the companion is then told)")
    config = load_controller(controller)
    margins = dict(config.delay_design.margins)
    for law in report["delay_margin_s"]:
        old = margins.get(law, LawMargin())
        stable, harmless = (_value(report, "delay_margin_s", law),
                            _value(report, "no_harm_margin_s", law))
        margins[law] = LawMargin(stable_s=stable if stable is not None else old.stable_s,
                                 no_harm_s=harmless if harmless is not None else old.no_harm_s)
    save_controller(replace(config, delay_design=replace(config.delay_design, margins=margins)),
                    controller, file_header(controller))
    return margins
