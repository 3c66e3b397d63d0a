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
