"""Operating the cell from anywhere: status, commands and liveliness over Zenoh (with TLS and
access control), the run's rerun recording and its replay (docs/operating.md)."""

from core.exports import lazy_exports

_EXPORTS = {
    "Operating": "attach",
    "attach": "attach",
    "CellClient": "client",
    "CommandReply": "client",
    "StatusFollower": "client",
    "CommandServer": "command_server",
    "HealthWatch": "liveliness",
    "StatusPublisher": "status",
    "status_key": "keys",
    "command_key": "keys",
    "alive_key": "keys",
    "write_recording": "recording",
    "make_cell_certs": "certs",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
