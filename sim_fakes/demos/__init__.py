"""Scripted tool-use demonstrations rendered by the sim camera: the tactile log's synthetic dataset."""

from core.exports import lazy_exports

_EXPORTS = {
    "make_hand": "hand",
    "DEMO_INTRINSICS": "render",
    "generate_dataset": "render",
    "write_demo": "render",
    "write_mesh_ply": "render",
    "DEMOS": "scripts",
    "DemoScript": "scripts",
    "ground_truth_types": "truth",
    "TOOLS": "tools",
    "make_tool": "tools",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
