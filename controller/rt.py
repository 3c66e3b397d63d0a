"""The control thread's periodic loop: absolute deadlines, sleep-then-spin, statistics.

Each release time is ``start + k * period`` (absolute, so errors never accumulate).
The loop sleeps until ``spin_s`` before the release and busy-waits the rest, because
a sleep alone wakes up late by the scheduler's latency (ms without SCHED_FIFO). A
cycle whose step ends after the next release *misses* that deadline; the loop then
skips the releases it can no longer meet instead of running a burst of late cycles.

Statistics: the period error is ``|actual period - nominal period|`` between
consecutive wake-ups (p50, p99, p99.9, max, and a histogram), plus the count of missed
deadlines; the step's own time per cycle, as wall time (wake-up to return) and as the
thread's CPU time (``time.thread_time_ns``: what the step computed, without the time it
was preempted or waited for the interpreter lock), p50/p99/max each; and each miss's
cause: ``late_wake`` when the loop woke more than half a period after its release (the
scheduler, not the loop), else ``long_step`` (the step ran past the next release). ``worst_second_misses`` is the
largest count in any one second of cycles (a burst). The garbage collector is paused
while the loop runs (its pauses are ms).

Process set-up for the loop lives in ``controller/rt_setup.py`` (SCHED_FIFO, mlockall,
single-threaded BLAS).
"""

import gc
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

# Period-error histogram bin edges (us); the last bin is open.
HISTOGRAM_EDGES_US = (0, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000)


@dataclass
class LoopStats:
    """What one run of the loop measured (times in ms unless named otherwise)."""

    hz: float
    cycles: int
    missed_deadlines: int
    period_error_p50_ms: float
    period_error_p99_ms: float
    period_error_p999_ms: float
    period_error_max_ms: float
    wake_latency_max_ms: float
    step_time_max_ms: float
    step_time_p50_ms: float = 0.0
    step_time_p99_ms: float = 0.0
    step_cpu_p50_ms: float = 0.0
    step_cpu_p99_ms: float = 0.0
    step_cpu_max_ms: float = 0.0
    miss_causes: dict = field(default_factory=dict)  # "long_step" / "late_wake" -> missed deadlines
    worst_second_misses: int = 0
    histogram: dict = field(default_factory=dict)  # "lo-hi us" -> count

    def summary(self) -> dict:
        return {"cycles": self.cycles, "period_error_p50_ms": self.period_error_p50_ms,
                "period_error_p99_ms": self.period_error_p99_ms, "period_error_p999_ms": self.period_error_p999_ms,
                "period_error_max_ms": self.period_error_max_ms, "missed_deadlines": self.missed_deadlines}


class PeriodicLoop:
    """Calls ``step()`` at ``hz`` until it returns False or the cycle budget is spent."""

    def __init__(self, hz: float, *, spin_s: float = 0.0003, clock: Callable[[], int] = time.monotonic_ns):
        if not hz > 0:
            raise ValueError(f"loop rate {hz} Hz must be > 0")
        self.hz, self.period_ns, self.spin_ns = hz, int(round(1e9 / hz)), int(spin_s * 1e9)
        self.clock = clock

    def run(self, step: Callable[[], bool], *, max_cycles: int | None = None,
            duration_s: float | None = None) -> LoopStats:
        """Run the loop; at least one of ``max_cycles``/``duration_s`` bounds it unless step() does."""
        budget = max_cycles if max_cycles is not None else (
            int(duration_s * self.hz) if duration_s is not None else None)
        wakes, lateness, work, cpu, misses = [], [], [], [], []  # misses: (cycle, deadlines, cause)
        missed, period, clock, thread_time = 0, self.period_ns, self.clock, time.thread_time_ns
        gc_was_enabled = gc.isenabled()
        gc.disable()
        try:
            release = clock() + period
            while budget is None or len(wakes) < budget:
                self._wait_until(release)
                woke, cpu0 = clock(), thread_time()
                keep_going = step()
                done, cpu1 = clock(), thread_time()
                wakes.append(woke)
                lateness.append(woke - release)
                work.append(done - woke)
                cpu.append(cpu1 - cpu0)
                if not keep_going:
                    break
                release += period
                if done > release:  # this cycle's work overran into the next period
                    skipped = (done - release) // period + 1
                    missed += skipped
                    late = lateness[-1] > period // 2
                    misses.append((len(wakes) - 1, skipped, "late_wake" if late else "long_step"))
                    release += skipped * period
        finally:
            if gc_was_enabled:
                gc.enable()
        return self._stats(np.array(wakes, np.int64), np.array(lateness), np.array(work), np.array(cpu), missed,
                           misses)

    def _wait_until(self, release: int) -> None:
        clock = self.clock
        remaining = release - clock()
        if remaining > self.spin_ns:
            time.sleep((remaining - self.spin_ns) / 1e9)
        while clock() < release:
            pass

    def _stats(self, wakes: np.ndarray, lateness: np.ndarray, work: np.ndarray, cpu: np.ndarray, missed: int,
               misses: list) -> LoopStats:
        errors_us = np.abs(np.diff(wakes) - self.period_ns) / 1e3 if wakes.size > 1 else np.zeros(1)
        p50, p99, p999 = np.percentile(errors_us, [50, 99, 99.9])
        counts, _ = np.histogram(errors_us, bins=list(HISTOGRAM_EDGES_US) + [np.inf])
        labels = [f"{lo}-{hi}us" for lo, hi in zip(HISTOGRAM_EDGES_US, HISTOGRAM_EDGES_US[1:])]
        labels.append(f">{HISTOGRAM_EDGES_US[-1]}us")
        work_p50, work_p99 = np.percentile(work, [50, 99]) / 1e6 if work.size else (0.0, 0.0)
        cpu_p50, cpu_p99, cpu_max = (*(np.percentile(cpu, [50, 99]) / 1e6), cpu.max() / 1e6) if cpu.size \
            else (0.0, 0.0, 0.0)
        causes = {"long_step": 0, "late_wake": 0}
        per_second: dict[int, int] = {}
        for cycle, deadlines, cause in misses:
            causes[cause] += deadlines
            second = int(cycle // self.hz)
            per_second[second] = per_second.get(second, 0) + deadlines
        return LoopStats(
            hz=self.hz, cycles=int(wakes.size), missed_deadlines=int(missed),
            period_error_p50_ms=round(float(p50) / 1e3, 4), period_error_p99_ms=round(float(p99) / 1e3, 4),
            period_error_p999_ms=round(float(p999) / 1e3, 4),
            period_error_max_ms=round(float(errors_us.max()) / 1e3, 4),
            wake_latency_max_ms=round(float(lateness.max()) / 1e6, 4) if lateness.size else 0.0,
            step_time_max_ms=round(float(work.max()) / 1e6, 4) if work.size else 0.0,
            step_time_p50_ms=round(float(work_p50), 4), step_time_p99_ms=round(float(work_p99), 4),
            step_cpu_p50_ms=round(float(cpu_p50), 4), step_cpu_p99_ms=round(float(cpu_p99), 4),
            step_cpu_max_ms=round(float(cpu_max), 4),
            miss_causes=causes, worst_second_misses=max(per_second.values(), default=0),
            histogram={label: int(c) for label, c in zip(labels, counts)})
