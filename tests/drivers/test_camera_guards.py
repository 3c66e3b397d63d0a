"""What the cell checks before it opens a real camera: libk4a (absent here), USB ids,
modes against intrinsics; and the doctor findings built from the same checks.

No real camera object is ever built in this process; where a check must run in the
camera process, it is spawned and fails there, cleanly.
"""

import ctypes
import multiprocessing as mp
from types import SimpleNamespace

import numpy as np
import pytest

from config.schema import Intrinsics
from core.errors import ConfigError, DeviceError
from drivers.camera import (
    K4aCalibrationStruct,
    azure_kinect_camera,
    azure_kinect_preflight,
    azure_settings,
    parse_calibration,
    read_calibration,
    realsense_camera,
    realsense_settings,
)
from drivers.inventory import camera_findings

DEPTH, COLOUR = SimpleNamespace(idVendor=0x045E, idProduct=0x097C, bus=2, address=5), \
    SimpleNamespace(idVendor=0x045E, idProduct=0x097D, bus=2, address=6)
D435 = SimpleNamespace(idVendor=0x8086, idProduct=0x0B07, bus=1, address=3)


def usb(*devices):
    return lambda: list(devices)  # every device on the bus, like usb.core.find(find_all=True)


def no_libusb():
    raise RuntimeError("No backend available")  # what pyusb's NoBackendError says


def found(_name):
    return "/usr/lib/x86_64-linux-gnu/libk4a.so.1.4"


@pytest.fixture
def kinect(sim_config):
    return sim_config.camera.model_copy(update={"kind": "azure_kinect"})  # WFOV 2x2-binned, 512x512


def test_the_shipped_kinect_modes_fit_the_shipped_intrinsics(kinect):
    s = azure_settings(kinect)
    assert (s.width, s.height, s.align_depth_to_colour) == (512, 512, False)  # wfov_2x2binned
    assert s.open3d_config()["depth_mode"] == "K4A_DEPTH_MODE_WFOV_2X2BINNED"


@pytest.mark.parametrize("update, needle", [
    ({"fps": 25.0}, "use 5, 15 or 30"),
    ({"depth_mode": "wfov_unbinned"}, "15 Hz at most"),
    ({"align_depth_to_colour": True}, "frames are 1280x720; set camera.intrinsics to 1280x720"),
    ({"colour_resolution": "480p"}, "not an Azure Kinect mode"),
])
def test_kinect_modes_are_checked_against_the_device_and_the_intrinsics(kinect, update, needle):
    with pytest.raises(ConfigError, match=needle):
        azure_settings(kinect.model_copy(update=update))


def test_missing_libk4a_is_reported_with_the_microsoft_package_and_no_process_starts(kinect):
    cam = azure_kinect_camera(kinect, find_library=lambda name: None, usb_find=usb(DEPTH, COLOUR))
    with pytest.raises(DeviceError, match="libk4a1.4 and libk4a1.4-dev"):
        cam.connect()
    assert cam.pid is None and not mp.active_children() and not cam.connected


def test_kinect_not_on_usb_is_a_device_error(kinect):
    with pytest.raises(DeviceError, match="045e:097c"):
        azure_kinect_preflight(kinect, find_library=found, usb_find=usb(D435))


def test_the_camera_process_checks_libk4a_again_before_any_sensor_exists(kinect):
    # The supervisor is told libk4a and the device exist; the camera process finds no
    # libk4a.so and refuses, instead of building an AzureKinectSensor that would abort.
    cam = azure_kinect_camera(kinect, find_library=found, usb_find=usb(DEPTH, COLOUR))
    with pytest.raises(DeviceError, match="cannot load libk4a.so"):
        cam.connect()
    assert cam.pid is None and not mp.active_children()


def test_k4a_calibration_struct_layout_and_units():
    assert ctypes.sizeof(K4aCalibrationStruct) == 1032  # sizeof(k4a_calibration_t) on x86-64
    cal = _filled_calibration()
    parsed = parse_calibration(cal, "000123")
    np.testing.assert_allclose(parsed.depth.K, [[504.0, 0, 320.5], [0, 505.0, 330.5], [0, 0, 1]], rtol=1e-6)
    # OpenCV order k1 k2 p1 p2 k3 k4 k5 k6 from libk4a's cx cy fx fy k1..k6 codx cody p2 p1
    np.testing.assert_allclose(parsed.depth.distortion, [1, 2, 14, 13, 3, 4, 5, 6], rtol=1e-6)
    np.testing.assert_allclose(parsed.T_colour_depth[:3, 3], [-0.032, -0.002, 0.004], rtol=1e-6)  # mm -> m
    assert (parsed.colour.width, parsed.colour.height) == (1280, 720)


def _filled_calibration() -> K4aCalibrationStruct:
    cal = K4aCalibrationStruct()
    cal.depth_camera.intrinsics.parameters[:14] = [320.5, 330.5, 504.0, 505.0, 1, 2, 3, 4, 5, 6, 0, 0, 13, 14]
    cal.depth_camera.resolution_width, cal.depth_camera.resolution_height = 640, 576
    cal.colour_camera.intrinsics.parameters[:4] = [640.0, 360.0, 600.0, 600.0]
    cal.colour_camera.resolution_width, cal.colour_camera.resolution_height = 1280, 720
    ext = cal.extrinsics[0][1]
    ext.rotation[:] = [1, 0, 0, 0, 1, 0, 0, 0, 1]
    ext.translation[:] = [-32.0, -2.0, 4.0]
    return cal


class FakeK4a:
    """Stands in for libk4a's C functions (ctypes passes byref objects; ``_obj`` is the target)."""

    def __init__(self, count=1):
        self.count, self.closed = count, 0

    def k4a_device_get_installed_count(self):
        return self.count

    def k4a_device_open(self, index, handle):
        return 0

    def k4a_device_get_calibration(self, handle, depth_mode, colour_resolution, cal):
        ctypes.memmove(ctypes.addressof(cal._obj), ctypes.addressof(_filled_calibration()),
                       ctypes.sizeof(K4aCalibrationStruct))
        return 0

    def k4a_device_get_serialnum(self, handle, buf, size):
        buf.value = b"000123"
        return 0

    def k4a_device_close(self, handle):
        self.closed += 1


def test_read_calibration_opens_reads_and_closes_the_device():
    lib = FakeK4a()
    cal = read_calibration(lib, 0, 2, 1)
    assert cal.serial == "000123" and cal.depth.width == 640 and lib.closed == 1
    with pytest.raises(DeviceError, match="lists 0 Azure Kinect"):
        read_calibration(FakeK4a(count=0), 0, 2, 1)


@pytest.fixture
def realsense(sim_config):
    return sim_config.camera.model_copy(update={
        "kind": "realsense", "intrinsics": Intrinsics(width=1280, height=720, fx=910, fy=910, cx=640, cy=360)})


def test_realsense_settings_and_refusals(realsense):
    assert realsense_settings(realsense)["color_resolution"] == "1280,720"
    with pytest.raises(ConfigError, match="aligns depth to colour only"):
        realsense_settings(realsense.model_copy(update={"align_depth_to_colour": False}))
    with pytest.raises(ConfigError, match="set camera.intrinsics to 640x480"):
        realsense_settings(realsense.model_copy(update={"colour_resolution": "480p"}))
    with pytest.raises(DeviceError, match="8086"):
        realsense_camera(realsense, usb_find=usb(DEPTH)).connect()


def test_realsense_through_the_real_open3d_api_without_a_device_is_a_device_error(realsense):
    # Passes the USB preflight with a fake listing; Open3D's RealSenseSensor then runs in
    # the camera process and finds no device.
    cam = realsense_camera(realsense, usb_find=usb(D435))
    with pytest.raises(DeviceError, match="RealSense 0 cannot be opened"):
        cam.connect()
    assert cam.pid is None


def test_doctor_findings_for_a_complete_kinect(kinect):
    findings = camera_findings(kinect, usb_find=usb(DEPTH, COLOUR), find_library=found)
    assert [(f.name, f.ok) for f in findings] == [("camera usb", True), ("libk4a", True)]
    assert "045e:097c (depth)" in findings[0].detail and "045e:097d (colour)" in findings[0].detail


def test_doctor_findings_say_what_is_missing_and_how_to_fix_it(kinect, realsense, sim_config):
    usb_only_depth, lib = camera_findings(kinect, usb_find=usb(DEPTH), find_library=lambda n: None)
    assert not usb_only_depth.ok and "missing 045e:097d (colour)" in usb_only_depth.detail
    assert not lib.ok and "libk4a1.4" in lib.fix and "[FAIL] libk4a" in lib.line()
    (no_backend, _) = camera_findings(kinect, usb_find=no_libusb, find_library=found)
    assert not no_backend.ok and "libusb-1.0-0" in no_backend.fix
    (rs,) = camera_findings(realsense, usb_find=usb(D435))
    assert rs.ok and "D435" in rs.detail
    (nothing,) = camera_findings(realsense, usb_find=usb())
    assert not nothing.ok and "USB 3" in nothing.fix
    (sim,) = camera_findings(sim_config.camera)
    assert sim.ok


def test_doctor_findings_with_the_real_pyusb_backend(kinect):
    findings = camera_findings(kinect)  # lists the real bus: no Kinect, no libk4a on this machine
    assert {f.name for f in findings} == {"camera usb", "libk4a"}
    assert all(f.ok or f.fix for f in findings)
