"""Config files: the shipped ones pass; each kind of error names its field path."""

import copy

import pytest
import yaml

from config.loader import load_config, parse_config, read_yaml, shipped_path
from controller.cli import main
from core.errors import ConfigError


@pytest.fixture()
def sim_dict():
    return read_yaml(shipped_path("sim"))


@pytest.mark.parametrize("name", ["sim", "cell"])
def test_shipped_configs_validate(name, capsys):
    assert main(["config", "validate", str(shipped_path(name))]) == 0
    assert capsys.readouterr().out.strip() == "ok"


def _errors(data) -> str:
    with pytest.raises(ConfigError) as info:
        parse_config(data)
    return str(info.value)


def test_unknown_key_is_named(sim_dict):
    sim_dict["ur5"]["hots"] = "192.168.1.10"
    message = _errors(sim_dict)
    assert "ur5.hots" in message and "unknown key" in message


def test_wrong_type_names_path_and_value(sim_dict):
    sim_dict["camera"]["intrinsics"]["fx"] = "wide"
    message = _errors(sim_dict)
    assert "camera.intrinsics.fx" in message and "'wide'" in message


def test_unknown_transport_is_refused(sim_dict):
    sim_dict["tactile"][0]["transport"] = "bluetooth"
    message = _errors(sim_dict)
    assert "tactile.0.transport" in message and "bluetooth" in message


def test_transport_must_fit_sensor_kind(sim_dict):
    sim_dict["tactile"][1]["transport"] = "can"  # Contactile speaks serial only
    assert "not available for contactile" in _errors(sim_dict)


def test_taxel_grid_larger_than_finger_is_refused(sim_dict):
    sim_dict["tactile"][0]["pads"][0]["rows"] = 20
    message = _errors(sim_dict)
    assert "xela/outer" in message and "20x4" in message and "enlarge gripper.finger" in message


def test_joint_limit_lengths_must_agree(sim_dict):
    sim_dict["panda"]["joint_limits"]["dq_max"] = [1.0, 1.0]
    assert "dq_max has 2 entries" in _errors(sim_dict)


def test_threshold_must_exceed_rest(sim_dict):
    sim_dict["tactile"][0]["tau_f"] = 0.9
    assert "tactile.0.tau_f" in _errors(sim_dict)


def test_every_error_is_listed(sim_dict):
    bad = copy.deepcopy(sim_dict)
    bad["ur5"]["hots"] = 1
    bad["camera"]["depth_scale"] = -1
    message = _errors(bad)
    assert "2 error(s)" in message and "ur5.hots" in message and "camera.depth_scale" in message


def test_yaml_syntax_error_names_the_line(tmp_path, capsys):
    path = tmp_path / "broken.yaml"
    path.write_text("name: x\ngeometry:\n  table: {size_xy: [1, 2]\nur5: 3\n")
    assert main(["config", "validate", str(path)]) == 1
    err = capsys.readouterr().err
    assert "YAML syntax error at line" in err


def test_validate_exits_nonzero_and_prints_each_error(tmp_path, sim_dict, capsys):
    sim_dict["gripper"]["slave_id"] = 900
    sim_dict["camera"]["kind"] = "webcam"
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(sim_dict))
    assert main(["config", "validate", str(path)]) == 1
    err = capsys.readouterr().err
    assert "gripper.slave_id: value 900" in err and "camera.kind: value 'webcam'" in err


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read config file"):
        load_config(tmp_path / "nope.yaml")
