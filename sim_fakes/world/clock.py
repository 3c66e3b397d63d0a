"""Simulated time shared by the world and every fake device."""


class SimClock:
    """A clock that only moves when the simulation advances it (ns, like monotonic_ns)."""

    def __init__(self, start_ns: int = 0):
        self._t_ns = int(start_ns)

    def now_ns(self) -> int:
        return self._t_ns

    def advance(self, dt_s: float) -> int:
        if dt_s < 0:
            raise ValueError(f"dt_s={dt_s}: simulated time cannot run backwards")
        self._t_ns += int(round(dt_s * 1e9))
        return self._t_ns
