"""What both simulated cells share: the seeded ``SimCell`` world, its ground truth behind
``oracle`` (scoring and the report only; the phases never read it), the target selector's
sim input, and robot time (the world's ``SimClock``: what the simulated robots spent moving)."""

from config.schema import CellConfig
from controller.assembly.truth import truth_report
from sim_fakes.world import SceneTruth, SimCell


class SimulatedWorld:
    """Base of ``DirectSimCell`` and ``SimulatedCell``."""

    def __init__(self, config: CellConfig, seed: int):
        self.config, self.seed = config, seed
        self.sim = SimCell(config, seed)
        self.oracle = SceneTruth(self.sim)  # scoring and reports only

    @property
    def target_mask_source(self):
        from controller.phases.declutter.devices import sim_target_mask

        return sim_target_mask(self.sim)

    def sim_time_s(self) -> float:
        """Simulated robot time (s) since the cell was built."""
        return self.sim.clock.now_ns() / 1e9

    def truth_report(self, results: dict, run_dir) -> dict:
        return truth_report(self.oracle, results, run_dir)
