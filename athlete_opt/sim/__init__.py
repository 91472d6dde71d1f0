"""The robot in simulation: Pinocchio dynamics, wheel contacts, servos, sensing and faults.

Typical use::

    import athlete_opt as ao
    robot = ao.AthleteModel.load()
    terrain = ao.Terrain.flat()
    sim = ao.sim.Simulator(robot, terrain, seed=0)
    sim.reset(robot.nominal_stance(ao.Pose2(0, 0, 0), terrain))
    res = sim.execute(ao.commands.Roll(2.0, 0.0))
    res.status, res.state.feet, res.drift

Modules: ``simulator`` (the :class:`Simulator`), ``contacts`` (penalty contact + stick-slip
friction), ``servos`` (implicit PD servos), ``kernel`` (the contact and servo laws of a physics
step as one compiled CasADi graph, the simulator's tight loop), ``controllers`` (the onboard
controllers that turn commands into joint references), ``sensing`` (cameras, satellite map),
``faults`` (the reality gap), ``state`` (results), ``dry_run`` (a command list executed in a
fresh simulator, per command outcomes for an operator to review), ``bounds`` (what the robot
refuses before moving), ``mujoco_model`` (the robot in MuJoCo, the peer oracle of the tests and
the benchmark).
"""

from __future__ import annotations

from athlete_opt.sim.contacts import ContactParams, HeightField, WheelContacts
from athlete_opt.sim.dry_run import CommandOutcome, DryRunResult, dry_run
from athlete_opt.sim.faults import Faults, RealityGap
from athlete_opt.sim.mujoco_model import mujoco_model
from athlete_opt.sim.sensing import Cameras, observe_terrain, satellite_map
from athlete_opt.sim.servos import ServoGains, Servos
from athlete_opt.sim.simulator import Limits, Measurement, NotCopyable, Simulator
from athlete_opt.sim.state import ExecutionResult, RobotState, Telemetry

__all__ = sorted(
    [
        "Cameras",
        "CommandOutcome",
        "ContactParams",
        "DryRunResult",
        "ExecutionResult",
        "Faults",
        "HeightField",
        "Limits",
        "Measurement",
        "NotCopyable",
        "RealityGap",
        "RobotState",
        "ServoGains",
        "Servos",
        "Simulator",
        "Telemetry",
        "WheelContacts",
        "dry_run",
        "mujoco_model",
        "observe_terrain",
        "satellite_map",
    ]
)
