"""``cell doctor`` with a fake USB backend under real pyusb, fake port lists and fake probes."""

import json
from types import SimpleNamespace

import pytest
import usb.core

from config.loader import load_config, shipped_path
from controller.cli import main
from controller.commands.doctor import run_doctor
from drivers.inventory import network_findings
from sim_fakes.inventory import FakeUsbDevice, fake_usb_find

FTDI = (0x0403, 0x6015)


@pytest.fixture(scope="module")
def cell_config():
    return load_config(shipped_path("cell"))  # gripper DAK1RQ4F, XELA slcan XELA0001, Contactile ttyACM0


def _port(device, vid=None, pid=None, serial=None, description=""):
    return SimpleNamespace(device=device, vid=vid, pid=pid, serial_number=serial, description=description)


def _ports(gripper="/dev/ttyUSB0", xela="/dev/ttyUSB1"):
    return lambda: [_port("/dev/ttyS0"), _port(gripper, *FTDI, "DAK1RQ4F", "FT230X Basic UART"),
                    _port(xela, *FTDI, "XELA0001", "FT230X Basic UART"),
                    _port("/dev/ttyACM0", 0x0483, 0x5740, "PTS0042", "PapillArray controller")]


def _usb(accessible=True):
    return fake_usb_find([FakeUsbDevice(*FTDI, "DAK1RQ4F", "FT230X", "FTDI", address=4, accessible=accessible),
                          FakeUsbDevice(*FTDI, "XELA0001", "FT230X", "FTDI", address=5, accessible=accessible),
                          FakeUsbDevice(0x045E, 0x097C, address=6), FakeUsbDevice(0x045E, 0x097D, address=7)])


def _doctor(config, **overrides):
    # inventory only: the protocol probes run against real fakes in test_doctor_probes.py
    kwargs = dict(comports=_ports(), usb_find=_usb(), find_library=lambda name: f"/usr/lib/lib{name}.so",
                  access=lambda path, mode: True, network=False, devices=False)
    kwargs.update(overrides)
    return run_doctor(config, **kwargs)


def _failed(report):
    return {f.name: f for f in report.failed}


def test_a_complete_cell_passes_every_check(cell_config):
    report = _doctor(cell_config)
    assert report.failed == [], report.text()
    assert [p.device for p in report.ports][1:3] == ["/dev/ttyUSB0", "/dev/ttyUSB1"]
    assert {d.serial_number for d in report.usb} >= {"DAK1RQ4F", "XELA0001"}
    text = report.text()
    assert "0403:6015" in text and "serial DAK1RQ4F" in text and "[ok] gripper usb" in text


def test_swapped_ftdi_adapters_are_told_apart_by_serial_number(cell_config):
    failed = _failed(_doctor(cell_config, comports=_ports(gripper="/dev/ttyUSB1", xela="/dev/ttyUSB0")))
    assert "serial DAK1RQ4F is at /dev/ttyUSB1" in failed["gripper port"].detail
    assert "set gripper.port to /dev/ttyUSB1" in failed["gripper port"].fix
    assert "tactile.0.port" in failed["tactile xela port"].fix


def test_missing_devices_and_unknown_serials_get_fix_hints(cell_config):
    failed = _failed(_doctor(cell_config, comports=lambda: [_port("/dev/ttyUSB0", *FTDI, "OTHER123")],
                             usb_find=fake_usb_find([FakeUsbDevice(*FTDI, "OTHER123")])))
    assert "/dev/ttyUSB0 serial OTHER123" in failed["gripper port"].detail
    assert "serial_number" in failed["gripper port"].fix
    assert "ttyACM0" in failed["tactile contactile port"].detail and "dmesg" in failed["tactile contactile port"].fix
    assert "serials OTHER123" in failed["gripper usb"].detail
    assert "045e:097c" in failed["camera usb"].detail


def test_unreadable_serials_and_ports_point_at_permissions(cell_config):
    failed = _failed(_doctor(cell_config, usb_find=_usb(accessible=False), access=lambda path, mode: False))
    assert "cannot be read" in failed["gripper usb"].detail and "udev" in failed["gripper usb"].fix
    assert "dialout" in failed["gripper port"].fix


def test_missing_libusb_is_reported_with_the_package_to_install(cell_config):
    def no_backend(**match):
        raise usb.core.NoBackendError("No backend available")

    failed = _failed(_doctor(cell_config, usb_find=no_backend))
    assert "libusb-1.0-0" in failed["usb (pyusb)"].fix and "libusb-1.0-0" in failed["camera usb"].fix


def test_unconfigured_serials_on_shared_ftdi_are_flagged(cell_config):
    config = cell_config.model_copy(deep=True)
    config.gripper.serial_number = ""
    failed = _failed(_doctor(config))
    assert "share FTDI 0403:6015" in failed["ftdi adapters"].detail and "gripper" in failed["ftdi adapters"].detail


def test_unreachable_services_are_reported(cell_config):
    def refuse(host, port, timeout):
        raise ConnectionRefusedError(111, "Connection refused")

    failed = {f.name: f for f in network_findings(cell_config, refuse) if not f.ok}
    assert "192.168.1.10:30004" in failed["ur5 rtde"].detail and "power the UR5" in failed["ur5 rtde"].fix
    assert "nothing answers" in failed["ur5 dashboard"].detail


def test_cli_doctor_prints_json_for_the_simulated_cell(capsys):
    # no TCP probes: a colleague's fake UR controller may be listening on the sim config's address
    rc = main(["doctor", "--config", str(shipped_path("sim")), "--json", "--skip-network", "--skip-devices"])
    report = json.loads(capsys.readouterr().out)
    names = [f["name"] for f in report["findings"]]
    assert rc == 0 and "ur5 rtde" not in names
    assert not any(n.startswith(("gripper", "tactile")) for n in names)  # all simulated: nothing to find
