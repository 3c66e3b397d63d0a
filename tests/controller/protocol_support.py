"""A short scene for the cycles through the real client stacks (each takes about a minute)."""

from pathlib import Path

from config.loader import load_config
from controller.commands.run import _scene_category
from controller.cycle import Job

SEED = 1  # the main job's scene, with less clutter and smaller budgets


def short_protocol_cycle(*, clutter: int, views: int = 2, touches: int = 2, transparent_touches: int = 4):
    """(config, job) of sim_light.yaml's seed-1 scene on the protocol stack, without the ambiguity
    rounds (test_ambiguity_loop.py has them) or the operating endpoint."""
    config = load_config(Path(__file__).resolve().parents[2] / "config" / "sim_light.yaml")
    config.simulation.clutter_count = clutter
    config.exploration.budget_views, config.exploration.budget_touches = views, touches
    config.exploration.budget_touches_transparent = transparent_touches
    config.operating.enabled = False
    config.supervisor.ambiguity_rounds = 0
    return config, Job(sim=True, seed=SEED, category=_scene_category(config, SEED), stack="protocol")
