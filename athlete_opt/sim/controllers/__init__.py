"""The robot's onboard controllers: they turn a command into joint references, tick by tick.

These are the robot's own executives (not the planners): each reads the *measured* state
(chassis pose, foot positions by forward kinematics, wheel headings, force-sensor readings --
true force plus drift) and produces the 42 joint references that the servos track. They use the
robot's closed-form leg IK only.

Common conventions:

* Paths are minimum-jerk in time, ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5``, with durations
  chosen so that every joint stays below ``speed_fraction`` of its velocity limit: a uniformly
  sampled joint path of length ``L`` [rad] takes ``T = 1.875 L / (f v_max)`` (1.875 is the peak
  of ``ds/dtau``; a non-uniform one is timed by its steepest segment).
* **Delta IK.** A loaded leg stands ``(tau - tau_ff) / kp`` short of its reference (joint sag;
  with the weight-distribution feedforward only its small residual). A controller that
  recomputed the references from the measured pose would drop that preload and the chassis
  would sink. So each controller records, at its start, ``offset = q_ref - IK(measured)`` per
  leg and adds it to every IK reference it computes (a leg whose offset exceeds 0.15 rad, i.e. a
  different IK branch, gets none).
* **Weight distribution.** :class:`LoadDistributor` runs underneath every controller (when
  ``Limits.load_distribution``): it feeds the torques of the best force distribution forward to
  the servos. Controllers that lift a foot first *shift the weight* off it (they add the leg to
  ``LoadDistributor.unload`` and wait until its sensor reads less than ``Limits.unload_force``,
  at most ``Limits.unload_time``), and the roll comes to rest for every scheduled lift and
  put-down.
* Wheels keep their current rolling direction (world heading of the fork's z axis) unless the
  command steers them.

The controllers talk to the robot only through :class:`~athlete_opt.sim.onboard.Onboard` (the
measured state, the servos, the force sensors, the local map's normals), never through the
simulator's ground truth. Modules: ``controller`` (the base, hold, a sequence), ``joint_move``,
``step``, ``shift``, ``roll`` (one controller each), ``load_distributor`` (the weight
distribution underneath them all) and ``common`` (minimum-jerk timing, the delta IK, load
targets).
"""

from __future__ import annotations

from athlete_opt.sim.controllers.common import (
    desired_loads,
    hip_levers,
    leg_ik,
    min_jerk,
    support_polygon,
)
from athlete_opt.sim.controllers.controller import Controller, HoldController, SequenceController
from athlete_opt.sim.controllers.joint_move import JointMoveController
from athlete_opt.sim.controllers.load_distributor import LoadDistributor
from athlete_opt.sim.controllers.roll import RollController
from athlete_opt.sim.controllers.shift import ShiftController
from athlete_opt.sim.controllers.step import StepController

__all__ = [
    "Controller",
    "HoldController",
    "JointMoveController",
    "LoadDistributor",
    "RollController",
    "SequenceController",
    "ShiftController",
    "StepController",
    "desired_loads",
    "hip_levers",
    "leg_ik",
    "min_jerk",
    "support_polygon",
]
