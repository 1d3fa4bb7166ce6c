"""``mission review`` of a ``mission fly`` run: the same metrics as ``mission fly`` for the
same flight, and the interactive report checked in a real browser (Chromium driven by
playwright): no console error, no network request, linked time axes, a searchable parameter
table and message browser."""

from __future__ import annotations

import json
import shutil

import pytest
from review_helpers import browser_page, mission_main

from mission.fly import fly
from mission.scenario import DEFAULT_SCENARIO

SHORT = DEFAULT_SCENARIO.parent / "short.toml"
RESULT_KEYS = ("bank_rms_before_deg", "bank_rms_after_deg", "sideslip_peak_deg",
               "alt_excursion_m", "airspeed_excursion_mps")  # mission.metrics.flight_metrics


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> dict:
    """The shipped 8 s check flight flown by ``mission fly`` (lockstep, pipe transport: the
    same bytes as UDP, no port), then reviewed from its folder."""
    d = tmp_path_factory.mktemp("review_fly")
    flown = fly(SHORT, out_dir=d / "short" / "ir_mrac", echo=False, transport="pipe")
    out = d / "review"
    assert mission_main(["review", str(d / "short" / "ir_mrac" / "companion.tlog"),
                         "--truth", str(d / "short" / "ir_mrac" / "truth.csv"),
                         "--out", str(out)]) == 0
    results = json.loads((out / "results.json").read_text())
    return {"dir": d, "flown": flown, "out": out, "results": results}


def test_reviewed_metrics_equal_mission_fly(run):
    log = run["results"]["logs"][0]
    assert log["name"] == "short/ir_mrac"  # the run's folder and law, not "companion.tlog"
    assert log["flight"]["windows_from"] == "scenario short"
    for key in RESULT_KEYS:
        assert log["flight"][key] == pytest.approx(run["flown"][key], abs=1e-9), key


def test_scenario_option_for_a_tlog_out_of_its_folder(run, tmp_path):
    alone = tmp_path / "flight.tlog"
    shutil.copy(run["dir"] / "short" / "ir_mrac" / "companion.tlog", alone)
    out = tmp_path / "o"
    assert mission_main(["review", str(alone), "--scenario", str(SHORT), "--out",
                         str(out)]) == 0
    flight = json.loads((out / "results.json").read_text())["logs"][0]["flight"]
    for key in RESULT_KEYS:
        assert flight[key] == pytest.approx(run["flown"][key], abs=1e-9), key


def test_comparison_labels_name_the_runs(run, tmp_path):
    other = tmp_path / "again" / "ir_mrac"
    shutil.copytree(run["dir"] / "short" / "ir_mrac", other)
    out = tmp_path / "o"
    assert mission_main(["review", str(run["dir"] / "short" / "ir_mrac" / "companion.tlog"),
                         str(other / "companion.tlog"), "--out", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["comparison"]["names"] == ["short/ir_mrac", "again/ir_mrac"]
    assert [lg["law"] for lg in res["logs"]] == ["ir_mrac", "ir_mrac"]


def _linked_ranges(tab) -> dict[str, list[float]]:
    return tab.evaluate("""() => Object.fromEntries(
        Array.from(document.querySelectorAll("div.plot[data-group='log0']"))
             .map(d => [d.id, d._fullLayout.xaxis.range.slice()]))""")


def test_report_in_a_real_browser(run):
    page = run["out"] / "report.html"
    with browser_page(page) as (tab, errors, requests):
        assert errors == []
        assert [u for u in requests if not u.startswith("file:")] == []
        before = _linked_ranges(tab)
        assert len(before) >= 4  # timeline, tracking, altitude, surfaces, loop, ...
        # a zoom by mouse on the tracking figure: drag across a third of its plot area
        track = tab.locator("h3:text-is('Tracking') + div.plot")
        drag = track.locator(".nsewdrag").first
        box = drag.bounding_box()
        y = box["y"] + box["height"] * 0.1
        tab.mouse.move(box["x"] + box["width"] * 0.3, y)
        tab.mouse.down()
        tab.mouse.move(box["x"] + box["width"] * 0.5, y, steps=8)
        tab.mouse.move(box["x"] + box["width"] * 0.6, y, steps=8)
        tab.mouse.up()
        tab.wait_for_timeout(500)
        after = _linked_ranges(tab)
        zoomed = after[track.get_attribute("id")]
        full = before[track.get_attribute("id")]
        assert zoomed[1] - zoomed[0] < 0.5 * (full[1] - full[0])
        for div, r in after.items():  # every linked figure shows the same range
            assert r == pytest.approx(zoomed, abs=1e-6), div
        # the parameter table: present and searchable
        params = tab.locator("#log0-params tr.row")
        assert params.count() > 50  # the fake vehicle answers the companion's parameter reads
        tab.fill("input[data-table='log0-params']", "SERVO1_")
        visible = [r for r in params.all() if r.is_visible()]
        assert visible and all("SERVO1_" in r.inner_text() for r in visible)
        # the message browser: every type with count and rate, searchable, plots on demand
        msgs = tab.locator("#log0-msgs tr.row")
        assert msgs.count() >= 8
        tab.fill("input[data-table='log0-msgs']", "ATTITUDE")
        shown = [r for r in msgs.all() if r.is_visible()]
        assert shown and all("ATTITUDE" in r.inner_text() for r in shown)
        tab.locator("button.field[data-msg='ATTITUDE'][data-field='roll']").click()
        traces = tab.evaluate("() => document.getElementById('log0-msgplot').data.length")
        assert traces == 1
        assert errors == []

