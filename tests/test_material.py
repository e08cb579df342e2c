"""Material files: loading, overrides and the messages for bad input."""


import pytest
import yaml
from click.testing import CliRunner

from dem_size.cli import main
from dem_size.config import DEFAULT_MATERIAL, ConfigError, load_material, parse_set
from dem_size.core import ModelParameters


def write(tmp_path, data, name="m.yaml"):
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return p


def default_data():
    return yaml.safe_load(DEFAULT_MATERIAL.read_text())


def test_default_material_matches_the_core_defaults():
    mat = load_material()
    # the surface compensation is the default concrete's (since 2026-12-21) but
    # not the core's: the core's tests derive their numbers with every bond its
    # family's
    assert mat.model_parameters() == ModelParameters(surface_compensation=True)
    g = mat.grading()
    assert g.aggregate_diameters == pytest.approx((4e-3, 10e-3))
    assert 0 < g.aggregate_volume_fraction < 1


def test_units_are_converted_to_si():
    mat = load_material(overrides=dict([parse_set("bonds.mm.modulus_gpa=30"),
                                        parse_set("bonds.itz.tensile_strength_mpa=2.5"),
                                        parse_set("phases.aggregate.contact_modulus_gpa=60"),
                                        parse_set("bonds.mm.friction_angle_deg=45")]))
    prm = mat.model_parameters()
    assert prm.families[0].modulus == 30e9
    assert prm.families[1].tensile_strength == 2.5e6
    assert prm.phases[1].contact_modulus == 60e9
    assert prm.phases[0].density == 2200
    assert prm.families[0].friction_angle_deg == 45.0  # degrees, as the key says


def test_set_overrides_any_key():
    mat = load_material(overrides=dict([parse_set("bonds.mm.modulus_gpa=35"),
                                        parse_set("grading.mortar_diameters_mm=[1.5, 2.5]")]))
    assert mat.model_parameters().families[0].modulus == 35e9
    assert mat.grading().mortar_diameters == pytest.approx((1.5e-3, 2.5e-3))


@pytest.mark.parametrize("key, value, words", [
    ("phases.mortar.contact_modulus_gpa", -3, "> 0"),
    ("phases.aggregate.friction", -0.1, ">= 0"),
    ("bonds.gamma", 0, "> 0"),
    ("grading.aggregate_volume_fraction", 1.2, "(0, 1)"),
    ("grading.aggregate_diameters_mm", [10, 4], "smallest <= largest"),
    ("bonds.itz.friction_angle_deg", 95, "[0, 90)"),
    ("numerics.dt_safety", "fast", "a number > 0"),
    ("bonds.mm.moment_factor", True, "[0, 1]"),
    ("numerics.local_damping", float("nan"), "[0, 1)"),
])
def test_impossible_values_name_the_file_and_key(tmp_path, key, value, words):
    data = default_data()
    node = data
    *parents, leaf = key.split(".")
    for p in parents:
        node = node[p]
    node[leaf] = value
    path = write(tmp_path, data)
    with pytest.raises(ConfigError) as err:
        load_material(path)
    msg = str(err.value)
    assert str(path) in msg and f"'{key}'" in msg and words in msg


def test_unknown_key_suggests_the_nearest(tmp_path):
    data = default_data()
    data["bonds"]["mm"]["modulus"] = 30
    path = write(tmp_path, data)
    with pytest.raises(ConfigError, match=r"unknown key 'bonds.mm.modulus' \(did you mean "
                                          r"'bonds.mm.modulus_gpa'\?\)"):
        load_material(path)


def test_missing_key(tmp_path):
    data = default_data()
    del data["numerics"]["dt_safety"]
    with pytest.raises(ConfigError, match="missing key 'numerics.dt_safety'"):
        load_material(write(tmp_path, data))


def test_yaml_syntax_error_names_the_line(tmp_path):
    path = write(tmp_path, "grading:\n  fuller_exponent: 0.5\n bad: [1, 2\n")
    with pytest.raises(ConfigError) as err:
        load_material(path)
    assert str(path) in str(err.value) and "line 3" in str(err.value)


def test_bad_overrides(tmp_path):
    with pytest.raises(ConfigError, match="unknown key 'bonds.mm.modulus'"):
        load_material(overrides={"bonds.mm.modulus": 3})
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        parse_set("bonds.gamma")
    with pytest.raises(ConfigError, match="is a section"):
        load_material(overrides={"bonds.mm": 3})
    with pytest.raises(ConfigError, match=r"with --set: 'bonds.gamma' must be a number > 0"):
        load_material(overrides={"bonds.gamma": -1})


def test_cli_prints_the_resolved_material_and_refuses_bad_input(tmp_path):
    runner = CliRunner()
    ok = runner.invoke(main, ["material", "--set", "bonds.gamma=0.4"])
    assert ok.exit_code == 0
    assert yaml.safe_load(ok.output)["bonds"]["gamma"] == 0.4
    bad = runner.invoke(main, ["material", "--set", "bonds.gama=0.4"])
    assert bad.exit_code == 2
    assert "did you mean 'bonds.gamma'" in bad.output
    missing = runner.invoke(main, ["material", "--material", str(tmp_path / "none.yaml")])
    assert missing.exit_code == 2 and "no such file" in missing.output
