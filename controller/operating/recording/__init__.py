"""The run's rerun recording (``run.rrd``), built from the run directory alone: the event log and
whatever the phases wrote under ``phases/<phase>/`` (docs/operating.md names the conventions).
rerun-sdk is imported only when a recording is written."""

from core.exports import lazy_exports

_EXPORTS = {"RECORDING": "rrd", "read_events": "rrd", "write_recording": "rrd", "RunFile": "run_files",
            "run_files": "run_files"}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
