"""The run's rerun recording (``run.rrd``), built from the run directory alone: the event log and
whatever the phases wrote under ``phases/<phase>/`` (docs/operating.md names the conventions).
rerun-sdk is imported only here, and only when a recording is written."""

from controller.operating.recording.rrd import RECORDING, write_recording

__all__ = ["RECORDING", "write_recording"]
