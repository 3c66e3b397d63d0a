"""A fake libusb backend for pyusb, so inventory code runs its real path without devices."""

from core.exports import lazy_exports

_EXPORTS = {
    "FakeUsbDevice": "usb",
    "fake_usb_find": "usb",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
