"""simulation.target_material: the benchmark's way to have transparent and opaque targets on any seed."""

import numpy as np

from config.loader import load_config, shipped_path
from sim_fakes.world import generate_scene


def test_a_set_target_material_changes_the_target_only():
    cfg = load_config(shipped_path("sim"))
    cfg.simulation.clutter_count, cfg.simulation.target_category = 3, "cup"
    drawn = generate_scene(cfg.simulation, cfg.geometry.table, 4)
    forced_to = "transparent" if drawn.target.material != "transparent" else "opaque"
    cfg.simulation.target_material = forced_to
    forced = generate_scene(cfg.simulation, cfg.geometry.table, 4)
    assert forced.target.material == forced_to
    assert [o.name for o in forced.objects] == [o.name for o in drawn.objects]
    for a, b in zip(drawn.objects, forced.objects):  # the same draws for everything else
        assert np.allclose(a.T_world_object, b.T_world_object)
        assert a.material == b.material or a.role == "target"
