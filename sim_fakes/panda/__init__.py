"""The Panda bridge's sim backend (a simulated Panda and Franka Hand) and a bridge child process for tests."""

from core.exports import lazy_exports

_EXPORTS = {
    "ROOT": "bridge_process",
    "SimBridgeProcess": "bridge_process",
    "free_tcp_endpoint": "bridge_process",
    "SimPandaBackend": "sim_backend",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
