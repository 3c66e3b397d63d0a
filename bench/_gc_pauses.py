"""Garbage-collector pauses during a benchmark window, from ``gc.callbacks``.

A collection holds the interpreter lock for its whole run, so every thread of the
process stalls with it: a full (generation 2) collection of the benchmark processes'
start-up heap took 26-30 ms on the 2-core VM, longer than a pty's 20 KiB buffer lasts at
the Contactile's 607 kB/s (33 ms). Reported per generation: count and longest pause (ms).
"""

import gc
import time


class GcPauses:
    """Context manager: records each collection's generation and duration while open."""

    def __init__(self):
        self.pauses: list[tuple[int, float]] = []  # (generation, ms)
        self._t0 = 0.0

    def _callback(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._t0 = time.perf_counter()
        else:
            self.pauses.append((info["generation"], (time.perf_counter() - self._t0) * 1e3))

    def __enter__(self):
        gc.callbacks.append(self._callback)
        return self

    def __exit__(self, *exc) -> None:
        gc.callbacks.remove(self._callback)

    def summary(self) -> dict:
        """{"gen0": {"count", "max_ms"}, ...} for the generations that ran, plus the frozen heap size."""
        out = {}
        for gen in sorted({g for g, _ in self.pauses}):
            ms = [d for g, d in self.pauses if g == gen]
            out[f"gen{gen}"] = {"count": len(ms), "max_ms": round(max(ms), 3)}
        out["frozen_objects"] = gc.get_freeze_count()
        return out
