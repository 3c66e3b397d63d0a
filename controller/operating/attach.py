"""Attach the operating layer to a supervisor for one run: the status publisher, the command
queryables and the liveliness tokens on one Zenoh session, and the run's rerun recording when
the run ends.

    with operating.attach(sup, config, record):
        sup.run(...)

Opening the session can fail (the endpoint is in use by another supervisor, a certificate is
missing): the run goes on without remote operation, the failure is recorded as an event and
said on stderr, and the cell stays operable from its own terminal.
"""

import sys

from controller.operating.command_server import CommandServer
from controller.operating.liveliness import HealthWatch
from controller.operating.status import StatusPublisher
from core.errors import CellError


class Operating:
    """What ``attach`` made; ``close()`` is idempotent."""

    def __init__(self, sup, config, record):
        self.sup, self.op, self.record = sup, config.operating, record
        self.cell_id = self.op.cell_id or config.name
        self.session = self.status = self.commands = self.health = None
        if self.op.enabled:
            self._open()

    def _open(self) -> None:
        import zenoh

        from controller.operating.session import supervisor_config

        try:
            self.session = zenoh.open(supervisor_config(self.op))
        except (zenoh.ZError, CellError) as exc:
            message = (f"operating: cannot serve cell {self.cell_id!r} on {self.op.listen}: {exc}; the run goes on "
                       "without remote status and commands (operate it from this terminal)")
            self.record.event("error", state=self.sup.state.value, error=message)
            print(message, file=sys.stderr, flush=True)
            return
        self.status = StatusPublisher(self.session, self.cell_id, self.sup)
        self.status.publish({"seq": None, "kind": "attached"})
        self.commands = CommandServer(self.session, self.cell_id, self.sup)
        self.health = HealthWatch(self.session, self.cell_id, self.sup.devices, self.status.health_changed,
                                  period_s=self.op.health_period_s)
        self.sup.listeners.append(self.status)

    def close(self) -> None:
        if self.status is not None and self.status in self.sup.listeners:
            self.sup.listeners.remove(self.status)
        for part in (self.health, self.commands, self.status):
            if part is not None:
                part.close()
        if self.session is not None:
            self.session.close()
        self.session = self.status = self.commands = self.health = None

    def finish(self) -> None:
        """Close, then write the run's recording (when asked for); a failed recording is recorded, not raised."""
        self.close()
        if not self.op.record:
            return
        from controller.operating.recording import write_recording

        try:
            path = write_recording(self.record.path)
        except Exception as exc:  # noqa: BLE001 - the run itself is done; say what the recording lacks
            self.record.event("error", state=self.sup.state.value, error=f"recording: {type(exc).__name__}: {exc}")
        else:
            self.record.event("recording", path=path.name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.finish()


def attach(sup, config, record) -> Operating:
    """The operating layer for ``sup`` as ``config.operating`` asks (nothing opens when disabled)."""
    return Operating(sup, config, record)
