"""The operating section refuses what would open the cell wider than asked, naming the field and
the fix; the ACL profile gets the config's common names; a missing certificate is named."""

import pytest

from config.loader import parse_config
from config.operating import OperatingConfig
from controller.operating.session import access_control, client_config, supervisor_config
from core.errors import ConfigError


def _errors(sim_config, **operating):
    data = sim_config.model_dump(mode="json") | {"operating": operating}
    with pytest.raises(ConfigError) as err:
        parse_config(data, "test.yaml")
    return str(err.value)


def test_tls_endpoints_need_all_three_files_and_tls_files_need_tls_endpoints(sim_config):
    msg = _errors(sim_config, listen=["tls/0.0.0.0:7460"], tls_certificate="s.pem")
    assert "operating" in msg and "tls/0.0.0.0:7460" in msg and "cell certs" in msg
    msg = _errors(sim_config, listen=["tls/h:1", "tcp/0.0.0.0:7460"], tls_certificate="s.pem",
                  tls_private_key="s.key", tls_root_ca="ca.pem")
    assert "tcp/0.0.0.0:7460" in msg and "bypasses" in msg
    assert "both an operator and a viewer" in _errors(sim_config, operators=["ann"], viewers=["ann"])
    assert "cell_id" in _errors(sim_config, cell_id="a/b")


def test_the_shipped_profile_gets_the_configured_names_and_missing_files_are_named(tmp_path):
    op = OperatingConfig(enabled=True, operators=["ann", "bo"], viewers=["cy"])
    subjects = {s["id"]: s["cert_common_names"] for s in access_control(op)["subjects"]}
    assert subjects == {"operators": ["ann", "bo"], "viewers": ["cy"]}
    assert access_control(op)["default_permission"] == "deny"
    tls = OperatingConfig(listen=["tls/localhost:7460"], tls_root_ca=str(tmp_path / "ca.pem"),
                          tls_certificate=str(tmp_path / "s.pem"), tls_private_key=str(tmp_path / "s.key"))
    with pytest.raises(ConfigError, match="operating.tls_root_ca.*ca.pem does not exist.*cell certs"):
        supervisor_config(tls)
    with pytest.raises(ConfigError, match="operating.acl_file"):
        access_control(OperatingConfig(acl_file=str(tmp_path / "none.json5")))
    with pytest.raises(ConfigError, match="--ca"):
        client_config("tls/localhost:7460")
    assert OperatingConfig(listen=["tcp/0.0.0.0:7460"]).client_endpoint() == "tcp/127.0.0.1:7460"
