"""The controller file's delay tables (``companion.gain_bands``): read, checked, written back,
and absent from a file that has none."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

import companion.controller_config
from companion.controller_config import ConfigError, load_controller, save_controller
from companion.gain_bands import DelayDesign

DESIGN = Path(companion.controller_config.__file__).parent / "designs" / "c172p.toml"

BANDS = """
[[delay_bands]]
min_delay_s = 0.04
max_delay_s = 0.08
[delay_bands.ir_mrac]
Gamma = 2.0

[[delay_bands]]
min_delay_s = 0.08
max_delay_s = 0.2
[delay_bands.ir_mrac]
Gamma = 0.5
omega_f = 4.0
[delay_bands.mrac]
Gamma = 1.0

[margins.ir_mrac]
stable_s = 0.156
no_harm_s = 0.12
[margins.nominal]
stable_s = 0.15
"""


def _bare(tmp_path: Path) -> Path:
    """The shipped file without its delay tables."""
    path = tmp_path / "bare.toml"
    save_controller(replace(load_controller(DESIGN), delay_design=DelayDesign()), path)
    return path


def _file(tmp_path: Path, extra: str) -> Path:
    path = tmp_path / "c.toml"
    path.write_text(_bare(tmp_path).read_text() + extra)
    return path


def test_bands_and_margins_are_read_over_the_files_gains(tmp_path):
    config = load_controller(_file(tmp_path, BANDS))
    design = config.delay_design
    assert [(b.min_delay_s, b.max_delay_s) for b in design.bands] == [(0.04, 0.08), (0.08, 0.2)]
    low, high = design.bands
    shipped = config.lateral.gains.ir_mrac
    assert low.gains["ir_mrac"] == replace(shipped, Gamma=2.0)  # the rest as [lateral.gains]
    assert high.gains["ir_mrac"] == replace(shipped, Gamma=0.5, omega_f=4.0)
    assert set(high.gains) == {"ir_mrac", "mrac"}
    assert design.band_for(0.05) is low and design.band_for(0.08) is high
    assert design.band_for(0.03) is None and design.band_for(0.2) is None
    assert design.margins["ir_mrac"].no_harm_s == 0.12
    assert design.margins["nominal"].no_harm_s is None


def test_save_writes_them_back(tmp_path):
    config = load_controller(_file(tmp_path, BANDS))
    out = tmp_path / "out.toml"
    save_controller(config, out)
    assert load_controller(out).delay_design == config.delay_design
    assert "omega_f = 4.0" in out.read_text() and "gamma_2" not in out.read_text().split(
        "[[delay_bands]]")[1]  # a band writes only what it changes


def test_a_file_without_them_has_none(tmp_path):
    design = load_controller(_bare(tmp_path)).delay_design
    assert design.bands == () and design.margins == {}
    assert "delay_bands" not in _bare(tmp_path).read_text()


def test_the_shipped_file_has_bands_and_margins():
    design = load_controller(DESIGN).delay_design
    assert design.band_for(0.05) is not None and "ir_mrac" in design.margins


@pytest.mark.parametrize("extra, key", [
    ("[[delay_bands]]\nmin_delay_s = 0.04\nmax_delay_s = 0.08\nwidth = 1\n",
     "delay_bands[0].width"),
    ("[[delay_bands]]\nmin_delay_s = 0.04\nmax_delay_s = 0.08\n[delay_bands.ir_mrac]\n"
     "Gama = 2.0\n", "delay_bands[0].ir_mrac.Gama"),
    ("[[delay_bands]]\nmin_delay_s = 0.04\nmax_delay_s = 0.08\n[delay_bands.ir_mrac]\n"
     "Gamma = -2.0\n", "delay_bands[0].ir_mrac.Gamma"),
    ("[[delay_bands]]\nmin_delay_s = 0.04\nmax_delay_s = 0.08\n[delay_bands.cg_mrac]\n"
     "Gamma_m = 2.0\n", "delay_bands[0].cg_mrac"),
    ("[[delay_bands]]\nmin_delay_s = 0.08\nmax_delay_s = 0.04\n", "delay_bands[0].max_delay_s"),
    ("[[delay_bands]]\nmin_delay_s = 0.0\nmax_delay_s = 0.9\n", "delay_bands[0].max_delay_s"),
    ("[[delay_bands]]\nmin_delay_s = 0.0\nmax_delay_s = 0.1\n[[delay_bands]]\n"
     "min_delay_s = 0.05\nmax_delay_s = 0.2\n", "delay_bands[1].min_delay_s"),
    ("[margins.ir_mrc]\nstable_s = 0.1\n", "margins.ir_mrc"),
    ("[margins.ir_mrac]\nno_harm = 0.1\n", "margins.ir_mrac.no_harm"),
    ("[margins.ir_mrac]\nno_harm_s = -0.1\n", "margins.ir_mrac.no_harm_s"),
])
def test_bad_tables_are_one_line_naming_the_key(tmp_path, extra, key):
    with pytest.raises(ConfigError) as err:
        load_controller(_file(tmp_path, extra))
    assert f": {key}: expected" in str(err.value) and "\n" not in str(err.value)
