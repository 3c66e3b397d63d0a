"""The scene generator: seeded, dense, and physically sensible."""

import numpy as np
import pytest

from core.errors import SceneError
from core.transforms import apply
from sim_fakes.world import CLEARANCE_M, generate_scene, sample_surface


@pytest.fixture(scope="module")
def world(sim_config):
    return generate_scene(sim_config.simulation, sim_config.geometry.table, seed=3)


def test_same_seed_same_scene(sim_config, world):
    again = generate_scene(sim_config.simulation, sim_config.geometry.table, seed=3)
    assert [o.name for o in again.objects] == [o.name for o in world.objects]
    for a, b in zip(world.objects, again.objects):
        assert a.shape.category == b.shape.category and a.material == b.material
        np.testing.assert_array_equal(a.T_world_object, b.T_world_object)
        np.testing.assert_array_equal(a.shape.parts[0].vertices, b.shape.parts[0].vertices)


def test_other_seed_other_scene(sim_config, world):
    other = generate_scene(sim_config.simulation, sim_config.geometry.table, seed=4)
    assert not np.allclose(other.target.T_world_object, world.target.T_world_object)


def test_scene_has_target_clutter_and_relations(sim_config, world):
    sim = sim_config.simulation
    roles = [o.role for o in world.objects]
    assert roles.count("target") == 1 and roles.count("table") == 1
    assert roles.count("clutter") == sim.clutter_count + sim.resting_on_target + sim.leaning_on_target
    relations = [o.relation for o in world.objects]
    assert relations.count("resting_on:target") == sim.resting_on_target
    assert relations.count("leaning_on:target") == sim.leaning_on_target


def test_nothing_interpenetrates(world):
    rng = np.random.default_rng(0)
    objects = world.objects[1:]
    samples = {o.name: apply(o.T_world_object, sample_surface(o.shape.parts, 300, rng)[0]) for o in objects}
    for a in objects:
        assert samples[a.name][:, 2].min() > -1e-4, f"{a.name} sinks into the table"
        for b in objects:
            if a is not b:
                assert b.signed_distance(samples[a.name]).min() > -1e-4, f"{a.name} penetrates {b.name}"


def test_leaning_and_resting_objects_touch_the_target(world):
    target = world.target
    rng = np.random.default_rng(1)
    for obj in world.objects:
        if obj.relation:
            pts = apply(obj.T_world_object, sample_surface(obj.shape.parts, 2000, rng)[0])
            gap = target.signed_distance(pts).min()
            assert 0 <= gap < CLEARANCE_M + 0.003, f"{obj.name} ({obj.relation}) is {gap * 1000:.1f} mm away"
    resting = next(o for o in world.objects if o.relation.startswith("resting"))
    assert resting.world_bounds()[0][2] >= target.world_bounds()[1][2]  # lies above the target's top
    leaning = next(o for o in world.objects if o.relation.startswith("leaning"))
    tilt = np.degrees(np.arccos(abs(leaning.T_world_object[2, 0])))  # slab's long axis from vertical
    assert 0 < tilt < 45


def test_impossible_scene_says_why(sim_config):
    sim = sim_config.simulation.model_copy(update={"clutter_count": 40})
    sim.placement_region = type(sim.placement_region)(min=[-0.12, -0.12, 0.0], max=[0.12, 0.12, 0.5])
    with pytest.raises(SceneError, match="reduce simulation.clutter_count"):
        generate_scene(sim, sim_config.geometry.table, seed=0)


def test_negative_seed_is_refused(sim_config):
    with pytest.raises(SceneError, match="seed=-1"):
        generate_scene(sim_config.simulation, sim_config.geometry.table, seed=-1)
