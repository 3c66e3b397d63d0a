"""controller.rt's periodic loop and the real-time process set-up.

Timing assertions are loose on purpose: the suite runs on a shared 2-core machine
without real-time scheduling, so only structure and gross errors are checked here;
`cell bench loop` measures the real figures.
"""

import subprocess
import sys
import time

import numpy as np
import pytest

from controller.rt import HISTOGRAM_EDGES_US, PeriodicLoop
from controller.rt_setup import pin_blas_threads


def test_loop_runs_the_cycles_at_the_period():
    calls = []
    stats = PeriodicLoop(1000).run(lambda: calls.append(time.monotonic_ns()) is None, max_cycles=300)
    assert stats.cycles == len(calls) == 300
    periods_ms = np.diff(calls) / 1e6
    assert np.median(periods_ms) == pytest.approx(1.0, abs=0.05)
    # absolute deadlines: the wake-ups stay on the 1 ms grid (a missed deadline skips whole periods)
    grid_periods = (calls[-1] - calls[0]) / 1e6
    assert grid_periods == pytest.approx(299 + stats.missed_deadlines, abs=3.0)
    summary = stats.summary()
    assert set(summary) == {"cycles", "period_error_p50_ms", "period_error_p99_ms", "period_error_p999_ms",
                            "period_error_max_ms", "missed_deadlines"}
    assert summary["period_error_p50_ms"] <= summary["period_error_p99_ms"] <= summary["period_error_max_ms"]
    assert sum(stats.histogram.values()) == 299 and len(stats.histogram) == len(HISTOGRAM_EDGES_US)


def test_an_overrun_counts_the_deadlines_it_misses_and_the_loop_rephases():
    n = [0]

    def step():
        n[0] += 1
        if n[0] == 10:
            time.sleep(0.0105)  # five 2 ms periods and a bit
        return True
    stats = PeriodicLoop(500).run(step, max_cycles=40)
    assert stats.missed_deadlines >= 5  # the overrun spans five periods; a busy machine may add more
    assert stats.period_error_max_ms > 8.0  # the late wake-up shows in the period error
    assert stats.cycles == 40  # no burst of catch-up cycles: the loop skipped the lost releases


def test_step_returning_false_ends_the_loop():
    n = [0]

    def step():
        n[0] += 1
        return n[0] < 5
    assert PeriodicLoop(500).run(step, duration_s=10.0).cycles == 5


def test_blas_is_pinned_through_the_loaded_openblas():
    import numpy  # noqa: F401  (loaded: the ctypes path is the one that matters)

    done = pin_blas_threads(1)
    assert "OPENBLAS_NUM_THREADS" in done and "set_num_threads" in done


def test_realtime_setup_says_what_it_got():
    """In a child process, so the test runner itself never becomes SCHED_FIFO."""
    code = ("from controller.rt_setup import enable_realtime, disable_realtime; "
            "s = enable_realtime(10); print(s.fifo, s.mlock, '|', s.message); disable_realtime()")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=30).stdout
    fifo, mlock, _, message = out.split(" ", 3)
    assert fifo in ("True", "False") and message.strip()
    if fifo == "True":
        assert "SCHED_FIFO priority 10" in message
    else:
        assert "not permitted" in message or "unavailable" in message


def test_the_steps_own_time_and_each_misss_cause_are_reported():
    import gc

    n, gc_on = [0], []

    def step():
        n[0] += 1
        gc_on.append(gc.isenabled())
        if n[0] == 20:
            end = time.perf_counter() + 0.0045  # computes for two periods and a bit
            while time.perf_counter() < end:
                pass
        return True
    stats = PeriodicLoop(500).run(step, max_cycles=50)
    assert not any(gc_on) and gc.isenabled()  # no collection pauses inside the loop, restored after
    # wall time holds the whole 4.5 ms; CPU time only what the thread got (a loaded machine preempts it)
    assert stats.step_time_max_ms >= 4.5 and 1.0 <= stats.step_cpu_max_ms <= stats.step_time_max_ms + 0.1
    assert stats.step_cpu_p50_ms <= stats.step_cpu_p99_ms <= stats.step_cpu_max_ms
    assert stats.step_time_p50_ms < 1.0 <= stats.step_time_max_ms
    assert stats.miss_causes["long_step"] >= 2 and stats.worst_second_misses >= 2
    assert sum(stats.miss_causes.values()) == stats.missed_deadlines
