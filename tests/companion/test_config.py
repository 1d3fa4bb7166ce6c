"""TOML errors a user can make: each one line naming file, key and expectation."""

import pytest

from companion.config import ConfigError, Table, load_toml


def write(tmp_path, text):
    path = tmp_path / "c.toml"
    path.write_text(text)
    return path


def test_typed_access_and_unknown_keys(tmp_path):
    path = write(tmp_path, 'law = "ir_mrac"\n[gains]\nGamma = 2.0\ngama_m = 20\n'
                           'K = [[1, 2], [3, 4]]\n')
    root = Table(load_toml(path), path)
    assert root.string("law", choices=["mrac", "ir_mrac"]) == "ir_mrac"
    gains = root.table("gains")
    assert gains.number("Gamma", positive=True) == 2.0
    assert gains.matrix("K", 2, 2) == [[1.0, 2.0], [3.0, 4.0]]
    assert gains.number("gamma_m", 20.0) == 20.0  # default: the misspelt key is not read
    with pytest.raises(ConfigError, match=r"c.toml: gains.gama_m: expected one of the known"):
        gains.done()


@pytest.mark.parametrize("text,key,expected", [
    ('x = "a"', "x", "a finite number"),
    ("x = nan", "x", "a finite number"),
    ("x = -1.0", "x", "a positive number"),
    ("x = true", "x", "a finite number"),
])
def test_number_errors(tmp_path, text, key, expected):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        Table(load_toml(path), path).number(key, positive=True)
    assert str(err.value).startswith(f"{path}: {key}: expected {expected}")


def test_file_level_errors(tmp_path):
    with pytest.raises(ConfigError, match="existing TOML file"):
        load_toml(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="valid TOML"):
        load_toml(write(tmp_path, "x = = 1"))
    path = write(tmp_path, "K = [[1, 2], [3]]\nlaw = 'x'\n")
    root = Table(load_toml(path), path)
    with pytest.raises(ConfigError, match="K: expected a 2 x 2 matrix"):
        root.matrix("K", 2, 2)
    with pytest.raises(ConfigError, match="law: expected one of mrac, ir_mrac, got 'x'"):
        root.string("law", choices=["mrac", "ir_mrac"])
    with pytest.raises(ConfigError, match="missing"):
        root.number("absent")
