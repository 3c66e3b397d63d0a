"""Factory calibration of an Azure Kinect, read from libk4a through ctypes.

Open3D's AzureKinectSensor does not expose the device calibration to Python, so
the camera process asks libk4a directly, before Open3D opens the device: open,
``k4a_device_get_calibration`` for the configured modes, read the serial, close.
Only ever called inside the camera process, after the library was found.

Units: intrinsics in pixels; libk4a's extrinsic translations are millimetres and are
converted to metres here. Distortion is returned in OpenCV's rational order
``[k1, k2, p1, p2, k3, k4, k5, k6]`` (libk4a's Brown-Conrady model is compatible).
"""

import ctypes
from dataclasses import dataclass

import numpy as np

from core.errors import DeviceError

# The one fix hint for a missing libk4a: the inventory, the replay and the driver all give it.
K4A_FIX = ("install Microsoft's Azure Kinect Sensor SDK packages libk4a1.4 and libk4a1.4-dev "
           "(apt, from packages.microsoft.com; the first install asks you to accept the EULA): Open3D "
           "loads the unversioned libk4a.so that the -dev package provides; then add the udev rule "
           "99-k4a.rules from the Azure-Kinect-Sensor-SDK repository so the camera opens without root")
K4A_LIBRARY = "libk4a.so"  # the unversioned name Open3D loads (provided by libk4a1.4-dev)
K4A_SUCCEEDED = 0
CALIBRATION_DEPTH, CALIBRATION_COLOUR = 0, 1


class _Extrinsics(ctypes.Structure):
    _fields_ = [("rotation", ctypes.c_float * 9), ("translation", ctypes.c_float * 3)]


class _Intrinsics(ctypes.Structure):
    # parameters: cx, cy, fx, fy, k1..k6, codx, cody, p2, p1, metric_radius
    _fields_ = [("type", ctypes.c_int), ("parameter_count", ctypes.c_uint), ("parameters", ctypes.c_float * 15)]


class _Camera(ctypes.Structure):
    _fields_ = [("extrinsics", _Extrinsics), ("intrinsics", _Intrinsics), ("resolution_width", ctypes.c_int),
                ("resolution_height", ctypes.c_int), ("metric_radius", ctypes.c_float)]


class K4aCalibrationStruct(ctypes.Structure):
    """``k4a_calibration_t``: extrinsics[source][target] over depth, colour, gyro, accel."""

    _fields_ = [("depth_camera", _Camera), ("colour_camera", _Camera), ("extrinsics", (_Extrinsics * 4) * 4),
                ("depth_mode", ctypes.c_int), ("color_resolution", ctypes.c_int)]


@dataclass(frozen=True)
class CameraModel:
    """One camera's factory model: K (3x3, px), OpenCV distortion (8,), image size (px)."""

    K: np.ndarray
    distortion: np.ndarray
    width: int
    height: int


@dataclass(frozen=True)
class K4aCalibration:
    """Both cameras and ``T_colour_depth`` (4x4, m): maps depth-camera points into the colour camera."""

    serial: str
    depth: CameraModel
    colour: CameraModel
    T_colour_depth: np.ndarray


def _camera_model(cam: _Camera) -> CameraModel:
    p = list(cam.intrinsics.parameters)
    cx, cy, fx, fy, k1, k2, k3, k4, k5, k6, _codx, _cody, p2, p1 = p[:14]
    K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
    return CameraModel(K, np.array([k1, k2, p1, p2, k3, k4, k5, k6]), cam.resolution_width, cam.resolution_height)


def parse_calibration(cal: K4aCalibrationStruct, serial: str) -> K4aCalibration:
    ext = cal.extrinsics[CALIBRATION_DEPTH][CALIBRATION_COLOUR]
    T = np.eye(4)
    T[:3, :3] = np.array(ext.rotation, float).reshape(3, 3)
    T[:3, 3] = np.array(ext.translation, float) / 1000.0  # libk4a: millimetres
    return K4aCalibration(serial, _camera_model(cal.depth_camera), _camera_model(cal.colour_camera), T)


def load_k4a():
    """The libk4a the way Open3D will load it; DeviceError with the fix when absent."""
    try:
        lib = ctypes.CDLL(K4A_LIBRARY)
    except OSError as exc:
        raise DeviceError(f"cannot load {K4A_LIBRARY} ({exc}); {K4A_FIX}") from exc
    lib.k4a_device_get_installed_count.restype = ctypes.c_uint32
    lib.k4a_device_open.argtypes = [ctypes.c_uint32, ctypes.POINTER(ctypes.c_void_p)]
    lib.k4a_device_close.argtypes = [ctypes.c_void_p]
    lib.k4a_device_get_calibration.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int,
                                               ctypes.POINTER(K4aCalibrationStruct)]
    lib.k4a_device_get_serialnum.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.POINTER(ctypes.c_size_t)]
    return lib


def read_calibration(lib, index: int, depth_mode: int, colour_resolution: int) -> K4aCalibration:
    """Open device ``index``, read its calibration for the given k4a mode enums, close it."""
    count = int(lib.k4a_device_get_installed_count())
    if count <= index:
        raise DeviceError(f"libk4a lists {count} Azure Kinect(s), camera.device_index={index} needs {index + 1}; "
                          "plug the camera in (USB 3, power supply connected) or fix device_index")
    handle = ctypes.c_void_p()
    if lib.k4a_device_open(index, ctypes.byref(handle)) != K4A_SUCCEEDED:
        raise DeviceError(f"libk4a cannot open Azure Kinect {index}: another program may hold it (close k4aviewer), "
                          "or the udev rule 99-k4a.rules is missing")
    try:
        cal = K4aCalibrationStruct()
        if lib.k4a_device_get_calibration(handle, depth_mode, colour_resolution, ctypes.byref(cal)) != K4A_SUCCEEDED:
            raise DeviceError(f"libk4a cannot read the calibration of Azure Kinect {index} "
                              f"(depth mode {depth_mode}, colour resolution {colour_resolution})")
        buf, size = ctypes.create_string_buffer(64), ctypes.c_size_t(64)
        ok = lib.k4a_device_get_serialnum(handle, buf, ctypes.byref(size)) == K4A_SUCCEEDED
        return parse_calibration(cal, buf.value.decode(errors="replace") if ok else "")
    finally:
        lib.k4a_device_close(handle)
