"""The law registry and the controller file's gains: one name -> law class and gains dataclass,
every value in a stated range, every bad value one error naming the file and the key."""

import inspect
import math
import re
from pathlib import Path

import numpy as np
import pytest

from companion.config import ConfigError
from companion.control.bases import StateBasis
from companion.control.cg_mrac import CGMRAC
from companion.control.cg_mrac_lateral import LateralCGMRAC
from companion.control.cmrac import CMRAC, CMRACGains
from companion.control.cmrac_lambda import CMRACLambda, CMRACLambdaGains
from companion.control.design import Design
from companion.control.gains import gain_range
from companion.control.ir_cmrac import IRCMRAC, IRCMRACGains
from companion.control.ir_mrac import IRMRAC, IRMRACGains
from companion.control.mrac import MRACGains, StandardMRAC
from companion.control.nominal import NominalLaw
from companion.control.registry import LAWS, build_law, law_entry
from companion.controller_config import load_controller, save_controller
from companion.core import FlightController

C172P = Path(__file__).parents[2] / "companion" / "designs" / "c172p.toml"


def _design() -> Design:
    return Design(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]),
                  K_x=[[2.46, 2.22]], K_r=[[2.46]], Q=np.eye(2))


def test_registry_builds_every_law_with_its_gains():
    design, basis = _design(), StateBasis(2)
    classes = {"nominal": NominalLaw, "mrac": StandardMRAC, "cmrac": CMRAC, "ir_mrac": IRMRAC,
               "cmrac_lambda": CMRACLambda, "ir_cmrac": IRCMRAC}
    assert set(LAWS) == set(classes)
    for name, cls in classes.items():
        law = build_law(name, design, basis, 0.01)
        assert type(law) is cls and law_entry(name).law is cls
        assert isinstance(getattr(law, "gains", law_entry(name).gains()), law_entry(name).gains)
    law = build_law("ir_mrac", design, basis, 0.01, IRMRACGains(Gamma=7.0, gamma_2=3.0))
    np.testing.assert_array_equal(law.Gamma, 7.0 * np.eye(2))
    assert law.gamma_2 == 3.0
    cmrac = build_law("cmrac", design, basis, 0.01, CMRACGains(omega_f=4.0),
                      discretization="explicit")
    assert cmrac.filters.omega_f == 4.0 and cmrac.discretization == "explicit"
    ir_cmrac = build_law("ir_cmrac", design, basis, 0.01, IRCMRACGains(gamma_4=2.5),
                         theta_step="explicit")
    assert ir_cmrac.gamma_4 == 2.5 and ir_cmrac.indirect.step == "explicit"


def test_every_law_takes_design_bases_gains_dt_then_keyword_options():
    """The one argument order (companion.control.registry): options are keyword-only."""
    for cls in (StandardMRAC, CMRAC, IRMRAC, CMRACLambda, IRCMRAC, CGMRAC, LateralCGMRAC):
        params = list(inspect.signature(cls.__init__).parameters.values())[1:]
        positional = [p.name for p in params if p.kind is p.POSITIONAL_OR_KEYWORD]
        assert positional[0] == "design" and positional[-2:] == ["gains", "dt"], cls
        assert all(p.kind is p.KEYWORD_ONLY for p in params[len(positional):]), cls


def test_registry_refuses_unknown_names_and_wrong_gains():
    with pytest.raises(ValueError, match="unknown law 'ir_mrc'; known: nominal, mrac"):
        build_law("ir_mrc", _design(), StateBasis(2), 0.01)
    with pytest.raises(TypeError, match="ir_mrac needs IRMRACGains, got MRACGains"):
        build_law("ir_mrac", _design(), StateBasis(2), 0.01, MRACGains())


@pytest.mark.parametrize("cls,name", [(MRACGains, "Gamma"), (CMRACGains, "gamma_c"),
                                      (IRMRACGains, "gamma_m"), (IRMRACGains, "omega_f"),
                                      (IRCMRACGains, "Gamma_W"), (CMRACLambdaGains, "omega_f")])
def test_gains_outside_their_range_are_refused(cls, name):
    low, high = gain_range(cls, name)
    cls(**{name: high})
    for bad in (low, 2 * high, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match=rf"{name} must be a number in \("):
            cls(**{name: bad})


def test_a_gain_whose_range_includes_zero_takes_zero_only():
    assert CMRACLambdaGains(gamma_c=0.0).gamma_c == 0.0  # standard MRAC (4.3)
    with pytest.raises(ValueError, match=r"gamma_c must be a number in \[0, 1000\]"):
        CMRACLambdaGains(gamma_c=-1e-9)


def test_a_learning_rate_may_be_a_matrix_where_declared():
    gains = IRMRACGains(Gamma=np.diag([1.0, 3.0]))
    law = build_law("ir_mrac", _design(), StateBasis(2), 0.01, gains)
    np.testing.assert_array_equal(law.Gamma, np.diag([1.0, 3.0]))
    with pytest.raises(ValueError, match="gamma_1 must be a number in"):
        IRMRACGains(gamma_1=np.eye(2))


def _edited(tmp_path: Path, old: str, new: str) -> Path:
    text = C172P.read_text()
    assert old in text, old
    path = tmp_path / "controller.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def _refused(path: Path, *words: str) -> str:
    with pytest.raises(ConfigError) as info:
        load_controller(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(path))
    for word in words:
        assert word in message, message
    return message


def test_misspelt_gain_is_an_error_naming_file_and_key(tmp_path):
    path = _edited(tmp_path, "[lateral.gains.ir_mrac]\nGamma = 10.0",
                   "[lateral.gains.ir_mrac]\nGama = 10.0")
    _refused(path, "lateral.gains.ir_mrac.Gama", "known keys: Gamma, gamma_1")


def test_flat_gains_table_of_the_old_layout_is_an_error(tmp_path):
    path = _edited(tmp_path, "[lateral.gains.mrac]\nGamma = 10.0\n",
                   "[lateral.gains]\nGamma = 10.0\n")
    _refused(path, "lateral.gains.Gamma")


def test_gain_out_of_range_is_an_error_naming_its_range(tmp_path):
    path = _edited(tmp_path, "[lateral.gains.ir_mrac]\nGamma = 10.0",
                   "[lateral.gains.ir_mrac]\nGamma = 1e9")
    _refused(path, "lateral.gains.ir_mrac", "Gamma must be a number in (0, 10000]")


@pytest.mark.parametrize("value", ["1000", "1000000000000000000000", "0"])
def test_rbf_grid_outside_its_range_is_refused_on_load(tmp_path, value):
    path = _edited(tmp_path, "rbf_per_axis = 2", f"rbf_per_axis = {value}")
    _refused(path, "lateral", "rbf_per_axis must be in 1..4")


def test_command_bank_limit_above_the_safety_envelope_is_refused(tmp_path):
    path = _edited(tmp_path, "max_bank_deg = 45.0", "max_bank_deg = 80.0")
    _refused(path, "commands.max_bank_deg (80)", "safety.max_bank_rad (60 deg)")


@pytest.mark.parametrize("old,new,words", [
    ("throttle_trim = 0.6977565437084419", "throttle_trim = 5",
     ("longitudinal.model", "throttle_trim must be in 0..1")),
    ("throttle = 0.6977565437084419", "throttle = 5", ("trim", "throttle must be in 0..1")),
    ("elevator = -0.17245679407567913", "elevator = -3", ("trim", "elevator must be in -1..1")),
])
def test_trims_outside_the_channels_range_are_refused(tmp_path, old, new, words):
    _refused(_edited(tmp_path, old, new), *words)


def test_each_law_flies_the_gains_of_its_own_table(tmp_path):
    path = _edited(tmp_path, "[lateral.gains.cmrac]\nGamma = 10.0\ngamma_c = 1.0",
                   "[lateral.gains.cmrac]\nGamma = 3.0\ngamma_c = 0.5")
    config = load_controller(path)
    cmrac = FlightController(config.with_law("cmrac"), compiled=False).lateral.law
    assert cmrac.gamma_c == 0.5 and cmrac.Gamma[0, 0] == 3.0
    ir_mrac = FlightController(config.with_law("ir_mrac"), compiled=False).lateral.law
    assert ir_mrac.Gamma[0, 0] == 10.0
    cg = FlightController(config.with_law("cg_mrac"), compiled=False).lateral.law
    assert cg.inner.gains.k_lambda == config.lateral.gains.cg_mrac.k_lambda


def test_controller_file_round_trips_with_every_gains_table(tmp_path):
    config = load_controller(C172P)
    out = tmp_path / "again.toml"
    save_controller(config, out)
    text = out.read_text()
    for law in ("mrac", "cmrac", "ir_mrac", "cg_mrac"):
        assert re.search(rf"^\[lateral\.gains\.{law}\]$", text, re.M)
    assert load_controller(out).lateral.gains == config.lateral.gains


def test_every_law_publishes_a_typed_record_of_its_internals():
    """internals() is a frozen record whose fields are the published names (read by name as
    the logs do), not a free-form dict."""
    import dataclasses

    from companion.control.law import Internals

    design, basis = _design(), StateBasis(2)
    for name in LAWS:
        law = build_law(name, design, basis, 0.01)
        for _ in range(3):
            law.step(np.array([0.1, 0.0]), np.array([0.2]), np.zeros(1))
        record = law.internals()
        assert isinstance(record, Internals) and dataclasses.is_dataclass(record), name
        names = [f.name for f in dataclasses.fields(record)]
        assert list(record) == names and len(record) == len(names)
        assert all(record[k] is getattr(record, k) for k in names)
        assert dict(record).keys() == set(names) and record.get("no_such") is None
        with pytest.raises(KeyError):
            record["no_such"]
        with pytest.raises(dataclasses.FrozenInstanceError):
            record.x_r = None
