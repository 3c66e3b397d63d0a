"""Process set-up for a real-time control loop: SCHED_FIFO, mlockall, one BLAS thread.

- ``enable_realtime``: SCHED_FIFO for the calling thread (Linux applies it per
  thread; threads created afterwards inherit it, so call it before connecting drivers
  whose receive threads should run at the same priority) and ``mlockall`` so that no
  page fault stalls a cycle. When not permitted it says so, and why, and carries on.
- ``freeze_heap``: after start-up, move every live object into the collector's permanent
  generation, so a later full collection scans only what was allocated since. A full
  collection holds the interpreter lock; over the benchmarks' start-up heap (~50,000
  objects: numpy, pydantic, the drivers) it took 26-30 ms on the 2-core VM, long enough for
  a 1 kHz Contactile stream to overflow a pty's buffer (dropped frames in ``cell bench
  tactile``); after the freeze no full collection took more than ~2 ms there.
- ``pin_blas_threads``: a multithreaded BLAS call in the control process costs hundreds
  of missed deadlines (REFERENCE.md). threadpoolctl is not installed, so: set the
  thread-count variables (effective if numpy is not imported yet) and, when an
  OpenBLAS is already loaded, call its ``*_set_num_threads`` through ctypes.
"""

import ctypes
import gc
import os
import re
from dataclasses import dataclass

BLAS_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS")
_MCL_CURRENT, _MCL_FUTURE = 1, 2
# Symbols of OpenBLAS builds: plain, 64-bit-int, and numpy's bundled scipy-openblas.
_OPENBLAS_SETTERS = ("openblas_set_num_threads", "openblas_set_num_threads64_",
                     "scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads")


@dataclass(frozen=True)
class RealtimeStatus:
    fifo: bool
    priority: int
    mlock: bool
    message: str


def enable_realtime(priority: int = 80, *, lock_memory: bool = True) -> RealtimeStatus:
    """SCHED_FIFO at ``priority`` for this thread, and locked memory; never raises."""
    notes, fifo, mlock = [], False, False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        fifo = True
        notes.append(f"SCHED_FIFO priority {priority}")
    except PermissionError:
        notes.append("SCHED_FIFO not permitted (needs root, CAP_SYS_NICE or an rtprio limit in "
                     "/etc/security/limits.conf): default scheduler, expect ms-level jitter")
    except (OSError, AttributeError) as e:
        notes.append(f"SCHED_FIFO unavailable ({e}): default scheduler, expect ms-level jitter")
    if lock_memory:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) == 0:
            mlock = True
            notes.append("memory locked (mlockall)")
        else:
            err = ctypes.get_errno()
            notes.append(f"mlockall failed ({os.strerror(err)}): page faults may stall cycles; "
                         "raise `ulimit -l` or run with CAP_IPC_LOCK")
    return RealtimeStatus(fifo, priority if fifo else 0, mlock, "; ".join(notes))


def prioritise_threads(thread_ids, priority: int) -> str:
    """SCHED_FIFO at ``priority`` for other threads of this process (e.g. a driver's I/O threads)."""
    done = []
    for tid in thread_ids:
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
            done.append(str(tid))
        except (PermissionError, OSError) as e:
            return f"could not raise thread {tid} to SCHED_FIFO {priority} ({e})"
    return f"threads {', '.join(done) or '(none)'} at SCHED_FIFO {priority}"


def process_thread_ids(pid: int) -> list[int]:
    """Linux thread ids of process ``pid`` (``/proc/PID/task``); empty when it is gone."""
    try:
        return sorted(int(t) for t in os.listdir(f"/proc/{pid}/task"))
    except (FileNotFoundError, ProcessLookupError):
        return []


def pin_threads(thread_ids, cpus) -> str:
    """CPU affinity ``cpus`` for each thread (Linux applies affinity per thread); says what it did."""
    done = []
    for tid in thread_ids:
        try:
            os.sched_setaffinity(tid, cpus)
            done.append(str(tid))
        except (PermissionError, OSError) as e:
            return f"could not pin thread {tid} to CPUs {sorted(cpus)} ({e})"
    return f"threads {', '.join(done) or '(none)'} on CPUs {sorted(cpus)}"


def disable_realtime() -> None:
    """Back to the default scheduler and pageable memory (for a comparison run)."""
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (PermissionError, OSError):
        pass
    ctypes.CDLL(None).munlockall()


def freeze_heap() -> int:
    """Collect once, then freeze what survives (``gc.freeze``); returns the frozen object count.

    Call it when the process has built its long-lived objects (config, drivers, models),
    before the real-time work starts. Objects created later are still collected."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def pin_blas_threads(n: int = 1) -> str:
    """Limit BLAS to ``n`` threads in this process; returns what was done."""
    for name in BLAS_ENV:
        os.environ[name] = str(n)
    done = [f"{'/'.join(BLAS_ENV)}={n}"]
    for path in _loaded_openblas():
        lib = ctypes.CDLL(path)
        for symbol in _OPENBLAS_SETTERS:
            if hasattr(lib, symbol):
                getattr(lib, symbol)(n)
                done.append(f"{symbol}({n}) in {os.path.basename(path)}")
                break
    return "; ".join(done)


def _loaded_openblas() -> list[str]:
    try:
        with open("/proc/self/maps") as f:
            return sorted(set(re.findall(r"(/\S*openblas\S*\.so\S*)", f.read())))
    except OSError:
        return []
