"""``mission margin``'s no-harm criterion (``mission.margin_no_harm``) and ``--write``
(``mission.margin_file``): the criterion on rows, the flights a search flies (each adaptive
law beside the nominal law at the same delay, with the fault), margin.json, the table and the
controller file's [margins]."""

from __future__ import annotations

import csv
import json
import shutil
import tomllib
from pathlib import Path

import pytest

import companion.controller_config
from companion.config import ConfigError
from companion.controller_config import load_controller
from mission.margin import find_margins, margin_table
from mission.margin_file import write_margins
from mission.margin_no_harm import no_harm

DESIGN = Path(companion.controller_config.__file__).parent / "designs" / "c172p.toml"


def _row(before, after, status="ok", dis="0", engaged="1.0"):
    return {"status": status, "disengagements": dis, "engaged_fraction": engaged,
            "bank_rms_before_deg": str(before), "bank_rms_after_deg": str(after)}


@pytest.mark.parametrize("law, ok", [
    (_row(0.22, 0.9), True),  # 1.1x before and 1.0x after, exactly
    (_row(0.23, 0.5), False), (_row(0.1, 0.91), False), (_row(0.1, 0.5, dis="1"), False),
    (_row(0.1, 0.5, engaged="0.994"), False), (_row(0.1, 0.5, engaged="0.9951"), True),
    (_row(0.1, 0.5, status="error: x"), False),
    (_row("", 0.5), False), (_row("nan", 0.5), False)])
def test_the_criterion(law, ok):
    assert no_harm(law, _row(0.2, 0.9, engaged="1.0")) is ok


def test_engaged_is_judged_against_the_nominal_laws():
    assert no_harm(_row(0.1, 0.5, engaged="0.988"), _row(0.2, 0.9, engaged="0.9875"))
    assert not no_harm(_row(0.1, 0.5, engaged="0.98"), _row(0.2, 0.9, engaged="0.9875"))


def test_a_failed_nominal_flight_is_harm():
    assert not no_harm(_row(0.1, 0.5), _row("", "", status="error: companion exited"))


def test_search_flies_each_law_beside_the_nominal_law_with_the_fault(tmp_path):
    report = find_margins("c172p", ["nominal", "mrac"], tmp_path, hi=0.3, tol_s=0.5,
                          duration_s=12.0, workers=2, echo=False, match_input_delay=True)
    with (tmp_path / "no_harm" / "cases.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert sorted((r["law"], r["act_delay_s"], r["input_delay_s"]) for r in rows) == [
        ("mrac", "0.0", "0.0"), ("mrac", "0.3", "0.3"),
        ("nominal", "0.0", "0.0"), ("nominal", "0.3", "0.3")]
    scenario = tomllib.loads((tmp_path / "no_harm" / "margin_c172p_fault.toml").read_text())
    assert scenario["fault"] == [{"t_s": 6.0, "name": "SIM_AIL_LOSS", "value": 0.6}]
    assert scenario["metrics"]["fault_t_s"] == 6.0
    assert set(report["no_harm_margin_s"]) == {"mrac"}  # the nominal law is the yardstick
    by = {(r["law"], r["act_delay_s"]): r for r in rows}
    at_zero = no_harm(by[("mrac", "0.0")], by[("nominal", "0.0")])
    assert (report["no_harm_margin_s"]["mrac"] is None) is (not at_zero)
    assert json.loads((tmp_path / "margin.json").read_text())["no_harm_margin_s"] == \
        report["no_harm_margin_s"]
    assert "no harm s" in margin_table(report)
    # the flights fly the file without [margins] (the gate must not stand in for the law)
    flown = tomllib.loads((tmp_path / "no_harm" / scenario["controller"]["file"]).read_text())
    assert "margins" not in flown


def test_write_merges_both_criteria_into_the_file(tmp_path):
    target = tmp_path / "c172p.toml"
    shutil.copy(DESIGN, target)
    report = {"input_delay_matched": True,
              "delay_margin_s": {"nominal": 0.144, "ir_mrac": 0.156, "mrac": None},
              "no_harm_margin_s": {"ir_mrac": 0.05, "mrac": 0.0875}}
    write_margins(report, target)
    margins = load_controller(target).delay_design.margins
    assert margins["ir_mrac"].stable_s == 0.156 and margins["ir_mrac"].no_harm_s == 0.05
    assert margins["nominal"].no_harm_s is None
    assert margins["mrac"].stable_s == 0.0  # failed at the lower bound: the gate acts always
    assert target.read_text().startswith("# Controller for c172p")
    with pytest.raises(ConfigError, match="match"):
        write_margins({**report, "input_delay_matched": False}, target)
