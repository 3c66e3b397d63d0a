"""Taxel arrays on the gripper's fingers: XELA uSkin (CAN / WebSocket) and Contactile PapillArray (serial),
with the shared reader, normaliser hooks and streaming base.
"""

from core.exports import lazy_exports

_EXPORTS = {
    "FrameParser": "contactile.framing",
    "payload_checksum": "contactile.framing",
    "ContactileSensor": "contactile.sensor",
    "FrameCounters": "reader",
    "RawSample": "reader",
    "TactileReader": "reader",
    "TaxelAssembler": "xela.can",
    "XelaCanSensor": "xela.can",
    "decode_taxel_payload": "xela.can",
    "taxel_index": "xela.can",
    "xela_sensor": "xela.can",
    "XelaServerSensor": "xela.server",
    "parse_server_message": "xela.server",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
