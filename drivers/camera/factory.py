"""One place that turns the camera section of the config into an RGBDCamera.

Real cameras come back as ProcessCameras (nothing is opened until ``connect()``);
recording directories replay in this process, MKV and bag files in a camera process
(their readers are native code too). The simulated camera is not made here: drivers
do not know the simulated world; ``SimCell`` builds it.
"""

import ctypes.util
from pathlib import Path

from config.schema import CameraConfig
from core.errors import ConfigError, DeviceError
from drivers.camera.k4a import K4A_FIX
from drivers.camera.process import ProcessCamera
from drivers.camera.replay import ReplayCamera, replay_source
from drivers.interfaces import RGBDCamera


def _mkv_preflight() -> None:
    missing = [lib for lib in ("k4a", "k4arecord") if ctypes.util.find_library(lib) is None]
    if missing:
        raise DeviceError(f"replaying an Azure Kinect MKV needs lib{' and lib'.join(missing)}, not installed; {K4A_FIX}")


def open_replay(path: Path, config: CameraConfig, *, name: str = "replay_camera") -> RGBDCamera:
    """A camera replaying ``path``: a recording directory, an Azure Kinect .mkv or a RealSense .bag."""
    path = Path(path)
    if path.suffix.lower() in (".mkv", ".bag"):
        preflight = _mkv_preflight if path.suffix.lower() == ".mkv" else None
        return ProcessCamera(replay_source(path, fps=config.fps), name=name, startup_timeout_s=config.startup_timeout_s,
                             max_restarts=0, preflight=preflight)
    return ReplayCamera(path, loop=config.replay_loop, fps=config.fps, name=name)


def open_camera(config: CameraConfig, *, replay_dir: Path | None = None) -> RGBDCamera:
    """The configured camera, or a replay of ``replay_dir`` whatever the kind (``cell run --camera-replay``)."""
    if replay_dir is not None:
        return open_replay(Path(replay_dir), config)
    if config.kind == "replay":
        return open_replay(Path(config.replay_path), config)
    if config.kind == "azure_kinect":
        from drivers.camera.azure_kinect import azure_kinect_camera

        return azure_kinect_camera(config)
    if config.kind == "realsense":
        from drivers.camera.realsense import realsense_camera

        return realsense_camera(config)
    raise ConfigError("camera.kind 'sim': the simulated camera is part of the simulated cell; run with --sim, "
                      "or set camera.kind to azure_kinect, realsense or replay")
