"""XELA uSkin: raw CAN through python-can (slcan), the vendor WebSocket server, and their wire tables."""
