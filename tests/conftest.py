"""Shared fixtures: the shipped configs, loaded once per test session."""

import os

import pytest

# Tests run single-threaded BLAS: deterministic timing, no oversubscription on 2 cores.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


@pytest.fixture(scope="session")
def sim_config():
    from config.loader import load_config, shipped_path

    return load_config(shipped_path("sim"))


@pytest.fixture(scope="session")
def ur5():
    """The UR5 kinematic model with the URDF's own limits (tests may override with their own fixture)."""
    from planning.kinematics import load_ur5

    return load_ur5()


@pytest.fixture(scope="session")
def panda():
    """The Panda kinematic model with the URDF's own limits."""
    from planning.kinematics import load_panda

    return load_panda()


@pytest.fixture(autouse=True, scope="module")
def _frozen_heap():
    """Each module starts with the heap so far frozen (controller.rt_setup.freeze_heap, as the cell
    does before its real-time work): a full collection of everything earlier modules left (torch,
    open3d, many worlds) can pause a servo stream past the RTDE watchdog in a timing test."""
    from controller.rt_setup import freeze_heap

    freeze_heap()
    yield
