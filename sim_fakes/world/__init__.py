"""The simulated world: scene generation, procedural shapes and meshes, ray-cast camera, tactile fingers,
gripper, arms and the shared clock, wired into a ``SimCell``. Ground truth lives here and nowhere else.
"""

from core.exports import lazy_exports

_EXPORTS = {
    "SimArm": "arms",
    "link_bodies": "bodies",
    "SEMANTIC_CLASSES": "camera",
    "SimCamera": "camera",
    "PANDA_HOME": "cell",
    "SimCell": "cell",
    "UR5_HOME": "cell",
    "SimClock": "clock",
    "CLUTTER_PARAMS": "clutter_shapes",
    "SimTactileSensor": "fingers",
    "SimGripper": "gripper",
    "OracleTarget": "oracle",
    "SceneTruth": "oracle",
    "TrueGeometry": "truth",
    "true_geometry": "truth",
    "CLEARANCE_M": "scene",
    "generate_scene": "scene",
    "CATEGORIES": "shapes",
    "CATEGORY_PARAMS": "shapes",
    "CLUTTER_KINDS": "shapes",
    "make_shape": "shapes",
    "part_to_open3d": "shapes",
    "part_volume": "shapes",
    "sample_surface": "shapes",
    "shape_volume": "shapes",
    "signed_distance": "shapes",
    "SimObject": "world",
    "World": "world",
    "table_object": "world",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
