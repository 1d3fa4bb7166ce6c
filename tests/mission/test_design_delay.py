"""``mission design --delay-band`` (``mission.design_delay``): the rule, the no-harm criterion,
the band arguments and the file written (rule only: the check flights are the README's)."""

from __future__ import annotations

from pathlib import Path

import pytest

import companion.controller_config
from companion.controller_config import ConfigError, load_controller
from mission.cli import main
from mission.design_delay import delay_band_of, parse_band, rule_scale
from mission.margin_no_harm import no_harm

SHIPPED = Path(companion.controller_config.__file__).parent / "designs" / "c172p.toml"


@pytest.fixture
def bare(tmp_path):
    """The shipped file without its delay tables."""
    from dataclasses import replace

    from companion.controller_config import save_controller
    from companion.gain_bands import DelayDesign

    path = tmp_path / "bare.toml"
    save_controller(replace(load_controller(SHIPPED), delay_design=DelayDesign()), path,
                    "Controller for c172p (bare)")
    return path


def test_rule_keeps_the_files_gains_up_to_the_reference_and_falls_as_one_over_tau():
    assert rule_scale(0.02, 0.03) == 1.0 and rule_scale(0.03, 0.03) == 1.0
    assert rule_scale(0.06, 0.03) == pytest.approx(0.5)
    assert rule_scale(0.09, 0.03) == pytest.approx(1 / 3)


def _row(before, after, status="ok", dis="0"):
    return {"status": status, "disengagements": dis, "bank_rms_before_deg": str(before),
            "bank_rms_after_deg": str(after), "engaged_fraction": "1.0"}


@pytest.mark.parametrize("law, ok", [
    (_row(0.21, 0.87), True), (_row(0.23, 0.5), False), (_row(0.1, 0.9), False),
    (_row(0.1, 0.5, dis="1"), False), (_row(0.1, 0.5, status="error: x"), False),
    (_row("", 0.5), False)])
def test_no_harm_is_1_1_before_and_1_0_after_the_nominal_laws(law, ok):
    assert no_harm(law, _row(0.2, 0.87)) is ok


def test_band_arguments():
    assert parse_band("0.04,0.06") == (0.04, 0.06)
    assert delay_band_of(0.05) == (0.04, 0.0625)
    with pytest.raises(ConfigError):
        parse_band("0.04")


def test_unchecked_bands_are_written_and_read_back(tmp_path, bare):
    out = tmp_path / "c.toml"
    assert main(["design", "--controller", str(bare), "--delay-band", "0.04,0.06",
                 "--delay-band", "0.06,0.09", "--ref-delay-s", "0.03", "--no-check",
                 "--out", str(out)]) == 0
    bands = load_controller(out).delay_design.bands
    assert [b.gains["ir_mrac"].Gamma for b in bands] == pytest.approx([2.5, 10 / 9])
    assert [b.gains["ir_mrac"].omega_f for b in bands] == pytest.approx([4.0, 8 / 3])
    assert out.read_text().startswith("# Controller for c172p (bare)")  # the header kept


@pytest.mark.parametrize("args, text", [
    (["--delay-band", "0.06,0.04"], "delay band"),
    (["--delay-band", "0.04,0.07", "--delay-band", "0.06,0.09"], "not overlapping"),
    (["--delay-band", "0.04,0.06", "--band-law", "cg_mrac"], "--law"),
    (["--delay-band", "0.04,0.06"], "no [margins.ir_mrac]"),
    ([], "--delay-band or --delay-s"),
])
def test_bad_arguments_are_one_line(tmp_path, capsys, bare, args, text):
    code = main(["design", "--controller", str(bare), "--no-check",
                 "--out", str(tmp_path / "c.toml"), *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and text in err[0]


def test_the_check_flies_every_plant_step_of_the_band():
    """SIM_ACT_DELAY rounds to JSBSim's 1/120 s: each step from the band's lower to its upper
    end is flown (harm is not monotone in the delay: the two ends are not enough)."""
    from companion.gain_bands import GainBand
    from mission.design_delay import check_delays

    assert check_delays(GainBand(0.09, 0.13)) == pytest.approx([k / 120 for k in range(11, 17)])
    assert check_delays(GainBand(0.04, 0.06)) == pytest.approx([5 / 120, 6 / 120, 7 / 120])


def test_check_flies_each_law_at_each_delay_told(tmp_path):
    """``check_band`` on the short scenario: the nominal law's rows are the nominal law's
    in-process flight at that delay (not the scenario's law), the law's fly the band's gains."""
    from dataclasses import replace

    from companion.gain_bands import GainBand
    from mission.design_delay import check_band, delayed_scenario
    from mission.inprocess import fly
    from mission.scenario import DEFAULT_SCENARIO

    short = DEFAULT_SCENARIO.parent / "short.toml"
    config = load_controller(SHIPPED)
    gains = replace(config.lateral.gains.ir_mrac, Gamma=2.0)
    _, rows = check_band(config, "ir_mrac", GainBand(0.025, 0.035, {"ir_mrac": gains}), short,
                         tmp_path, workers=2)
    assert set(rows) == {"25.0.nominal", "25.0.ir_mrac", "33.3.nominal", "33.3.ir_mrac"}
    told = replace(config, actuators=replace(config.actuators, input_delay_s=4 / 120))
    (tmp_path / "again").mkdir()
    path = delayed_scenario(short, 4 / 120, tmp_path / "again")
    nominal = fly(path, law="nominal", config=told).metrics
    assert float(rows["33.3.nominal"]["bank_rms_before_deg"]) == pytest.approx(
        nominal["bank_rms_before_deg"], rel=1e-5)
    banded = replace(told, lateral=replace(told.lateral, gains=replace(
        told.lateral.gains, ir_mrac=gains)))
    adaptive = fly(path, law="ir_mrac", config=banded).metrics
    assert float(rows["33.3.ir_mrac"]["bank_rms_after_deg"]) == pytest.approx(
        adaptive["bank_rms_after_deg"], rel=1e-5)


def test_a_second_law_joins_the_bands_of_the_first(tmp_path, bare):
    first, second = tmp_path / "a.toml", tmp_path / "b.toml"
    assert main(["design", "--controller", str(bare), "--delay-band", "0.04,0.06",
                 "--ref-delay-s", "0.03", "--no-check", "--out", str(first)]) == 0
    assert main(["design", "--controller", str(first), "--delay-band", "0.04,0.06",
                 "--delay-band", "0.08,0.1", "--band-law", "cmrac", "--ref-delay-s", "0.05",
                 "--no-check", "--out", str(second)]) == 0
    low, high = load_controller(second).delay_design.bands
    assert low.gains["ir_mrac"].Gamma == pytest.approx(2.5)
    assert low.gains["cmrac"].Gamma == pytest.approx(10 * (0.05 / 0.06) ** 2)
    assert low.gains["cmrac"].omega_f == pytest.approx(8 * 0.05 / 0.06)
    assert set(high.gains) == {"cmrac"}


def test_a_law_failing_its_check_leaves_the_band_its_old_gains_do_not_stay():
    from dataclasses import replace

    from companion.gain_bands import GainBand
    from mission.design_delay import merged_bands

    gains = load_controller(SHIPPED).lateral.gains
    old_c, old_i = replace(gains.cmrac, Gamma=0.3), replace(gains.ir_mrac, Gamma=0.5)
    old = (GainBand(0.04, 0.06, {"ir_mrac": old_i}),
           GainBand(0.09, 0.13, {"cmrac": old_c, "ir_mrac": old_i}))
    new_c = replace(gains.cmrac, Gamma=2.0)
    low, high = merged_bands(old, {(0.04, 0.06): {"cmrac": new_c}, (0.09, 0.13): {}}, ["cmrac"])
    assert low.gains == {"ir_mrac": old_i, "cmrac": new_c}
    assert high.gains == {"ir_mrac": old_i}  # cmrac failed there: none of its gains fly
    assert merged_bands(old, {(0.05, 0.07): {}}, ["ir_mrac"]) == old[1:]  # overlapped: replaced


def test_a_band_needs_a_file(capsys):
    assert main(["design", "--delay-band", "0.04,0.06", "--no-check"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--controller" in err[0]
