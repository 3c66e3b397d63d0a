"""ur5.model in the config: the rate limit of the model, the shipped cell's choice."""

import pytest

from config.loader import load_config, parse_config, read_yaml, shipped_path
from core.errors import ConfigError


def _with_ur5(**ur5):
    data = read_yaml(shipped_path("sim"))
    data["ur5"].update(ur5)
    return parse_config(data)


def test_a_cb3_ur5_at_500_hz_is_refused_with_field_value_and_fix():
    with pytest.raises(ConfigError) as info:
        _with_ur5(model="ur5", rtde_frequency_hz=500)
    text = str(info.value)
    assert "ur5" in text and "rtde_frequency_hz=500" in text and "125" in text and "CB3" in text


@pytest.mark.parametrize("model, hz", [("ur5", 125), ("ur5e", 500), ("ur10", 100), ("ur10e", 500)])
def test_rates_up_to_the_models_are_accepted(model, hz):
    assert _with_ur5(model=model, rtde_frequency_hz=hz).ur5.model == model


def test_an_unknown_model_is_refused():
    with pytest.raises(ConfigError, match="model"):
        _with_ur5(model="ur3")


def test_the_shipped_cell_is_a_cb3_ur5_at_its_rate_with_the_check_on():
    ur5 = load_config(shipped_path("cell")).ur5
    assert (ur5.model, ur5.rtde_frequency_hz, ur5.remote_control_check) == ("ur5", 125, True)
