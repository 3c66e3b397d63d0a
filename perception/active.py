"""The joint choice of the next action: a camera view or a touch, by information gain minus cost.

Every candidate of both sensors is scored on the same occupancy grid
(``perception.information_gain``); the net score of an action is its expected
gain minus its energy cost D(a) (the seed's formulation; views are cheaper than
touches). On a transparent target (from the transparency heuristic) the camera
returns no depth on the target, so a view's gain is weighted nearly to nothing.
The ``active`` strategy takes the best net score until the budget is spent or the
best falls below a threshold; the baselines are the seed's: ``uniform`` (views on
the hemisphere and touches on the 3 cm grid, in order), ``random`` (the same
candidates in random order), ``vision_only`` and ``touch_only`` (``active`` with
one sensor). Baselines take their views first, then their touches. ``active_pose`` chooses
as ``active`` does; after the budget the explore phase adds touches that tell the
remaining pose hypotheses apart (``controller/phases/explore_pose.py``).
"""

from dataclasses import dataclass, field

import numpy as np

from core.errors import PerceptionError

STRATEGIES = ("active", "random", "uniform", "vision_only", "touch_only", "active_pose")
KINDS = ("view", "touch")


@dataclass(frozen=True)
class Budget:
    """How many views and touches an exploration may spend."""

    views: int
    touches: int

    def of(self, kind: str) -> int:
        return self.views if kind == "view" else self.touches


@dataclass(frozen=True)
class Costs:
    """Energy costs D(a) (bits), the view weight on a transparent target and the stopping threshold."""

    view: float
    touch: float
    transparent_view_weight: float
    min_net_gain: float


@dataclass(frozen=True)
class Choice:
    """The chosen action: its kind, its index among that kind's candidates, and why."""

    kind: str
    index: int
    gain: float  # expected gain (bits), after the transparency weight
    net: float  # gain - cost


@dataclass
class Selector:
    """Picks actions for one strategy; remembers what it has spent and done."""

    strategy: str
    budget: Budget
    costs: Costs
    transparent: bool
    rng: np.random.Generator
    used: dict = field(default_factory=lambda: {"view": 0, "touch": 0})
    done: dict = field(default_factory=lambda: {"view": set(), "touch": set()})

    def __post_init__(self):
        if self.strategy not in STRATEGIES:
            raise PerceptionError(f"strategy={self.strategy!r}: choose one of {', '.join(STRATEGIES)}")
        if self.strategy == "vision_only":
            self.budget = Budget(self.budget.views, 0)
        elif self.strategy == "touch_only":
            self.budget = Budget(0, self.budget.touches)

    def allowed(self, kind: str, n_candidates: int) -> bool:
        return self.used[kind] < self.budget.of(kind) and len(self.done[kind]) < n_candidates

    def choose(self, view_gains: np.ndarray, touch_gains: np.ndarray) -> Choice | None:
        """The next action, or None when the budget is spent (or, for the active ones, gains are too low)."""
        gains = {"view": np.asarray(view_gains, float), "touch": np.asarray(touch_gains, float)}
        if self.transparent:
            gains["view"] = gains["view"] * self.costs.transparent_view_weight
        if self.strategy in ("random", "uniform"):
            choice = self._baseline(gains)
        else:
            choice = self._best(gains)
        if choice is not None:
            self.used[choice.kind] += 1
            self.done[choice.kind].add(choice.index)
        return choice

    def refund(self, choice: Choice) -> None:
        """The chosen action could not be executed: it stays done, but does not count against the budget."""
        self.used[choice.kind] -= 1

    def _net(self, kind: str, gains: np.ndarray) -> np.ndarray:
        return gains - (self.costs.view if kind == "view" else self.costs.touch)

    def _best(self, gains: dict) -> Choice | None:
        best = None
        for kind in KINDS:
            if not self.allowed(kind, len(gains[kind])):
                continue
            net = self._net(kind, gains[kind])
            net[list(self.done[kind])] = -np.inf  # a repeat only resamples the noise
            i = int(np.argmax(net))
            if best is None or net[i] > best.net:
                best = Choice(kind, i, float(gains[kind][i]), float(net[i]))
        if best is None or best.net < self.costs.min_net_gain:
            return None
        return best

    def _baseline(self, gains: dict) -> Choice | None:
        for kind in KINDS:  # views first: the camera is the cheap sensor
            n = len(gains[kind])
            if not self.allowed(kind, n):
                continue
            left = [i for i in range(n) if i not in self.done[kind]]
            i = left[0] if self.strategy == "uniform" else int(self.rng.choice(left))
            return Choice(kind, i, float(gains[kind][i]), float(self._net(kind, gains[kind])[i:i + 1][0]))
        return None
