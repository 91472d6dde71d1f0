"""The robot link: what the executive needs of the robot it drives (a Protocol).

The executive never reaches into a simulator: it reads the robot's state, sends it one command
at a time and asks for terrain, through any object with the four methods of
:class:`RobotLink` (:class:`athlete_opt.sim.Simulator` is one; a proxy to a robot in another
process is another). The states and results it gets back are read through
:class:`LinkState` and :class:`LinkResult`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from athlete_opt.errors import InvalidInput

if TYPE_CHECKING:
    from athlete_opt.commands import Command
    from athlete_opt.status import Status
    from athlete_opt.terrain import Terrain

__all__ = ["LinkResult", "LinkState", "RobotLink", "check_link"]


class LinkState(Protocol):
    """The robot at one instant (e.g. :class:`athlete_opt.sim.RobotState`).

    Attributes:
        t: mission time [s].
        q: configuration ``(nq,)``: free flyer ``x y z qx qy qz qw`` (world frame), 42 joints.
        contacts: ``(6,)`` bool, the wheel carries load.
        tau: joint torques ``(nv,)`` [N m] (0 on the six base rows).
    """

    t: float
    q: np.ndarray
    contacts: np.ndarray
    tau: np.ndarray


class LinkResult(Protocol):
    """The outcome of one command (e.g. :class:`athlete_opt.sim.ExecutionResult`).

    Attributes:
        status: ``Status.OK`` or why not (``TIPPED``, ``REFUSED``, ``SLIPPED``, …).
        state: the robot at the end.
        message: what happened, in words.
        legs: for ``REFUSED``, the legs whose force sensors drifted.
    """

    status: Status
    state: LinkState
    message: str
    legs: tuple[int, ...]


@runtime_checkable
class RobotLink(Protocol):
    """The robot as the executive sees it."""

    def state(self) -> LinkState:
        """The robot now."""
        ...

    def execute(self, command: Command) -> LinkResult:
        """Run one command to its end (or its abort) and report."""
        ...

    def observe_terrain(self) -> Terrain:
        """The terrain the cameras see now (NaN where unseen), world frame."""
        ...

    def satellite_map(self) -> Terrain:
        """The coarse map of the whole area the route is planned on."""
        ...


def check_link(link: object) -> RobotLink:
    """``link`` if it has the methods a run needs (``satellite_map`` only without a map).

    Raises:
        InvalidInput: naming the first method it lacks.
    """
    for name in ("state", "execute", "observe_terrain"):
        if not callable(getattr(link, name, None)):
            raise InvalidInput(
                f"the robot link (sim) must provide {name}(); got a {type(link).__name__} "
                "(see athlete_opt.executive.link.RobotLink)"
            )
    return link  # type: ignore[return-value]
