"""The controller family's base: ``start`` once, ``update`` every tick; hold; a sequence."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from athlete_opt.status import Status

if TYPE_CHECKING:
    from athlete_opt.sim.onboard import Onboard

__all__ = ["Controller", "HoldController", "SequenceController"]


class Controller:
    """Base class: ``start`` once, then ``update`` every control tick until it returns None.

    Attributes:
        nominal_duration: planned duration [s] (for time-outs and random failures).
        expect_slip: wheels may slide during this command without it being ``SLIPPED``.
        expected_delta: ``(dx, dy, dz)`` [m] world displacement of the chassis the command
            intends.
        expected_dyaw: intended chassis yaw change [rad].
    """

    nominal_duration: float = 0.0
    expect_slip: bool = False

    def __init__(self) -> None:
        self.expected_delta = np.zeros(3)
        self.expected_dyaw = 0.0

    def start(self, sim: Onboard) -> str | None:
        """Plan from the measured state; return an error message if no reference exists."""
        return None

    def update(self, sim: Onboard, t: float) -> np.ndarray | None:
        """Joint references ``(42,)`` for time ``t`` [s] since the start, or None when done."""
        raise NotImplementedError

    def finish(self, sim: Onboard) -> tuple[Status, str] | None:
        """Final check of the outcome (None: fine)."""
        return None


class HoldController(Controller):
    """Hold the current references for ``duration`` [s]."""

    def __init__(self, duration: float) -> None:
        super().__init__()
        self.nominal_duration = float(duration)

    def start(self, sim: Onboard) -> str | None:
        """Plan from the measured state (see :meth:`Controller.start`)."""
        self.ref = sim.q_ref.copy()
        return None

    def update(self, sim: Onboard, t: float) -> np.ndarray | None:
        """The joint references for time ``t`` (see :meth:`Controller.update`)."""
        return None if t > self.nominal_duration + 1e-9 else self.ref


class SequenceController(Controller):
    """Run controllers one after the other (each starts from the state the previous left)."""

    def __init__(self, parts: list[Controller]) -> None:
        super().__init__()
        self.parts = parts

    @property
    def nominal_duration(self) -> float:  # type: ignore[override]
        """Sum of the parts' (planned or estimated) durations [s]."""
        return sum(p.nominal_duration for p in self.parts)

    def start(self, sim: Onboard) -> str | None:
        """Plan from the measured state (see :meth:`Controller.start`)."""
        self._k = 0
        self._t0 = 0.0
        return self.parts[0].start(sim)

    def update(self, sim: Onboard, t: float) -> np.ndarray | None:
        """The joint references for time ``t`` (see :meth:`Controller.update`)."""
        while self._k < len(self.parts):
            ref = self.parts[self._k].update(sim, t - self._t0)
            if ref is not None:
                return ref
            bad = self.parts[self._k].finish(sim)
            if bad is not None:
                self.failure = bad
                return None
            self._k += 1
            self._t0 = t
            if self._k < len(self.parts):
                err = self.parts[self._k].start(sim)
                if err is not None:
                    self.failure = (Status.UNREACHABLE, err)
                    return None
        return None

    def finish(self, sim: Onboard) -> tuple[Status, str] | None:
        """Final check (see :meth:`Controller.finish`)."""
        return getattr(self, "failure", None)
