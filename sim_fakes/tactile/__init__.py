"""Byte-level fakes of the XELA (slcan, virtual CAN, WebSocket server) and Contactile devices, their force
sources, and the simulated tactile feed process for real-time loops.
"""

from core.exports import lazy_exports

_EXPORTS = {
    "FakeContactile": "contactile",
    "encode_packet": "contactile",
    "CLEARANCE": "feed",
    "STOP": "feed",
    "TactileFeedChannel": "feed",
    "ForceSource": "force_sources",
    "PeriodicPress": "force_sources",
    "ScriptedPress": "force_sources",
    "no_contact": "force_sources",
    "FakeXelaSlcan": "xela",
    "FakeXelaVirtual": "xela",
    "taxel_payload": "xela",
    "FakeXelaServer": "xela_server",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
