"""Serial adapters are opened by serial number; the path is a fallback only without one."""

import os
from types import SimpleNamespace

import pytest

from core.errors import DeviceError
from drivers.gripper import RobotiqGripper
from drivers.serial_port import resolve_serial_port
from drivers.tactile import ContactileSensor
from perception.tactile.normalise import normaliser_for
from sim_fakes.gripper import FakeRobotiq
from sim_fakes.tactile import FakeContactile, ScriptedPress
from config.hand_geometry import taxel_layout


def lister(*ports):
    """What pyserial's list_ports would report: (device, serial number) pairs (no USB here)."""
    return lambda: [SimpleNamespace(device=d, serial_number=sn, vid=0x0403, pid=0x6015) for d, sn in ports]


def test_the_serial_number_wins_over_a_swapped_path():
    ports = lister(("/dev/ttyUSB0", "XELA0001"), ("/dev/ttyUSB1", "DAK1RQ4F"))  # swapped at boot
    assert resolve_serial_port("gripper", "gripper", "/dev/ttyUSB0", "DAK1RQ4F", comports=ports) == "/dev/ttyUSB1"


def test_without_a_serial_number_the_path_is_opened():
    assert resolve_serial_port("gripper", "gripper", "loop://", "", comports=lister()) == "loop://"


def test_a_missing_serial_names_the_path_and_what_is_there():
    ports = lister(("/dev/ttyUSB0", "XELA0001"))
    with pytest.raises(DeviceError) as info:
        resolve_serial_port("gripper", "gripper", "/dev/ttyUSB0", "DAK1RQ4F", comports=ports)
    text = str(info.value)
    assert "DAK1RQ4F" in text and "/dev/ttyUSB0" in text and "XELA0001" in text and "gripper.serial_number" in text


def test_by_id_links_are_a_second_source(tmp_path):
    link = tmp_path / "usb-FTDI_FT230X_Basic_UART_DAK1RQ4F-if00-port0"
    link.symlink_to("/dev/null")
    assert resolve_serial_port("gripper", "gripper", "", "DAK1RQ4F", comports=lister(),
                               by_id_dir=str(tmp_path)) == str(link)


def test_the_gripper_opens_its_adapter_by_serial_number(sim_config):
    with FakeRobotiq(sim_config.gripper, time_scale=50.0) as fake:
        cfg = sim_config.gripper.model_copy(update={"port": "/dev/ttyUSB0", "serial_number": "DAK1RQ4F"})
        gripper = RobotiqGripper(cfg, comports=lister(("/dev/ttyUSB0", "XELA0001"), (fake.port, "DAK1RQ4F")))
        gripper.connect()
        try:
            assert gripper.activate().activated
        finally:
            gripper.close()
        with pytest.raises(DeviceError, match="no serial port has serial number DAK1RQ4F"):
            RobotiqGripper(cfg, comports=lister((fake.port, "XELA0001"))).connect()


def test_the_contactile_controller_opens_by_serial_number(sim_config):
    cfg = next(s for s in sim_config.tactile if s.kind == "contactile")
    cfg = cfg.model_copy(update={"transport": "serial", "baseline_samples": 5, "rate_hz": 1000})
    with FakeContactile(cfg, ScriptedPress(taxel_layout(cfg, sim_config.gripper.finger)), seed=1) as fake:
        cfg = cfg.model_copy(update={"port": "/dev/ttyACM0", "serial_number": "PTS00042"})
        sensor = ContactileSensor(cfg, sim_config.gripper.finger, normaliser_for(cfg),
                                  comports=lister((os.path.realpath(fake.port), "PTS00042")))
        with sensor:
            sensor.start()
            assert sensor.latest().forces.shape == (18, 3)
