"""The robot: a Pinocchio floating-base dynamics simulator that executes commands.

**Dynamics.** The full model (free-flyer chassis + 36 leg joints + 6 wheels, ``nv = 48``) is
integrated with the articulated-body algorithm, ``a = ABA(q, v, tau, f_ext)``, where ``f_ext`` are
the wheel-terrain contact wrenches (:mod:`athlete_opt.sim.contacts`) and ``tau`` the servo
torques (:mod:`athlete_opt.sim.servos`). The step is semi-implicit Euler on the configuration
manifold::

    v' = v + dt a,          q' = pin.integrate(q, dt v')

with the servo PD terms implicit (a joint armature ``kp dt^2 + kd dt``, see ``servos``). Pinocchio
4.1's constraint solvers were not used: the penalty model is explicit, cheap, gives friction with
stiction (no creep while standing) and is stable at the step sizes that matter (measured):

* with *explicit* PD servos at the gains needed to stand (``kp = 1e5 N m/rad``) ``dt = 2 ms``
  diverged within a second; the implicit armature removes that limit;
* what remains explicit is the contact: the wheel's vertical mode on the ground is
  ``sqrt(K / m) ~ 100 rad/s`` and the stiffest loaded-wrist mode ~240 rad/s, i.e.
  ``omega dt = 0.24`` at 1 ms and 0.48 at 2 ms (semi-implicit Euler needs < 2);
* the default is ``dt = 1 ms``; ``dt = 2 ms`` also passes every simulator test (free fall,
  standing, steps, rolls, tipping, slip) at about twice the speed.

**Cost.** The physics step is a tight loop on fixed buffers: one forward kinematics; the
contact law of the six wheels and the servo law as one compiled CasADi graph
(:class:`~athlete_opt.sim.kernel.PhysicsKernel`: the laws' operations traced once and evaluated
through CasADi's ``FunctionBuffer``, reading the wheels' placements and velocities in
Pinocchio's data and writing the wheel wrenches where ABA reads them); ABA (world convention)
and the Euler step. The laws on Python floats (:meth:`WheelContacts.step
<athlete_opt.sim.contacts.WheelContacts.step>`, :class:`~athlete_opt.sim.servos.ServoTick`)
stay the reference and the fallback (used if Pinocchio's memory is not laid out as the graph
reads it): the same contact model, trajectories within ~1e-8 (``tests/test_sim_kernel.py``).
Measured in one run against MuJoCo on the same URDF at ``dt = 1 ms``
(``benchmarks/bench_sim.py``; the shared 2-core machine is loaded, so only the in-run ratios
mean something, +-20 % between runs): the loop alone runs at ~1.0 of MuJoCo's ``mj_step`` rate
per CPU second (it was 0.45-0.5; a step is ~4 us of kinematics, ~12 us of compiled laws,
~18 us of ABA and ~4 us of Euler step), whole commands at ~0.5-0.75 (they were 0.3-0.5). The
rest is the onboard side, each part at its own rate: the controllers at ``control_rate``
(100 Hz; the roll's per-leg IK at 10 Hz, on Python floats:
:func:`~athlete_opt.sim.controllers.common.leg_ik_floats`), the weight distribution (its
force QP at 5 Hz, its feedback at 50 Hz: at 25 Hz a step ended with its feet loaded 280 /
1950 N instead of ~1400 N each; now the largest part of what is left, ~15 us per physics
step), the execution monitor (tilt every tick; support polygon, clearance and map every
20 ms) and the telemetry (20 Hz).

**Control.** An onboard controller (:mod:`athlete_opt.sim.controllers`) runs at
``control_rate`` (100 Hz); it reads the measured state and sets the joint references for the next
tick, which the servos track with a linear ramp between ticks. The references are rate limited to
the joint velocity limits. Underneath, the weight-distribution controller
(:class:`~athlete_opt.sim.controllers.LoadDistributor`, ``limits.load_distribution``, 50 Hz)
feeds the torques of the best contact-force distribution of the measured stance forward to the
servos and corrects them by force feedback, so the legs share the load as the planners' force
checks assume (measured: within ~5 % of ``stability.contact_forces``' largest utilisation when
settled, against 1.25-1.45x for the stiff PD servos alone), and the controllers shift the weight
off a foot before they lift it.

**Outcome.** Every tick the simulator checks for tipping (chassis tilt beyond ``limits.tilt``,
the chassis touching the ground, or the centre of mass outside the support polygon of the loaded
wheels while the chassis falls), servo saturation longer than ``limits.torque_grace`` (the
command is aborted: ``TORQUE_LIMIT``), tracking errors, and wheel slip; a command then settles and
returns an :class:`~athlete_opt.sim.state.ExecutionResult`.
"""

from __future__ import annotations

import copy
import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from athlete_opt.commands import (
    Command,
    JointMove,
    Recalibrate,
    Roll,
    Rotate,
    ShiftChassis,
    Step,
)
from athlete_opt.errors import InvalidInput, OffMap
from athlete_opt.geometry import signed_distance
from athlete_opt.robot import AthleteModel
from athlete_opt.sim.bounds import (
    check_command,
    check_duration,
    describe_bounds,
    is_number,
    off_map,
    roll_duration,
)
from athlete_opt.sim.contacts import ContactParams, HeightField, WheelContacts
from athlete_opt.sim.controllers import (
    Controller,
    HoldController,
    JointMoveController,
    LoadDistributor,
    RollController,
    SequenceController,
    ShiftController,
    StepController,
    leg_ik,
    support_polygon,
)
from athlete_opt.sim.faults import Faults, RealityGap
from athlete_opt.sim.kernel import PhysicsKernel
from athlete_opt.sim.onboard import Measurement
from athlete_opt.sim.sensing import Cameras, observe_terrain, satellite_map
from athlete_opt.sim.servos import ServoGains, Servos, ServoTick
from athlete_opt.sim.state import ExecutionResult, RobotState, Telemetry, rpy_of
from athlete_opt.stance import Stance
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

__all__ = ["Limits", "Measurement", "NotCopyable", "Simulator"]


class NotCopyable(InvalidInput):
    """A simulator was pickled or shallow-copied: use ``copy.deepcopy`` or a new Simulator."""


_G = 9.81


@dataclass(frozen=True)
class Limits:
    """Thresholds of the execution monitor and of the onboard controllers.

    Attributes:
        tilt: chassis tilt [rad] beyond which the robot has tipped.
        fall_speed: chassis sink rate [m/s] (or tilt rate [rad/s]) that, with the centre of
            mass outside the support polygon, means the robot is falling over.
        slip: distance [m] a loaded wheel may slide during a command before it is ``SLIPPED``.
        torque_grace: time [s] a servo may stay saturated before the command is aborted. A
            servo already saturated when the command starts (a load the command did not
            cause, e.g. a recovery from an aborted step) aborts it only if it yields further,
            its tracking error growing by more than ``yield_tolerance`` [rad].
        tracking: joint error [rad] that, held for ``tracking_grace`` [s], aborts a command.
        tracking_grace: see ``tracking``.
        final_tracking: joint error [rad] allowed at the end of a command.
        foot: distance [m] from a step's target allowed for the foot at the end.
        touch_force: sensed normal force [N] that means "this foot is on the ground".
        splay: stance preload [m], used only without ``load_distribution``: loaded feet are
            commanded this far radially outward of where they stand (at reset and after every
            touch-down); friction holds them, so the ground pushes each foot inward by a few
            hundred newtons -- a crude stand-in for the internal forces of the torque-optimal
            distribution, which relieve the hip pitch joints. The weight-distribution
            controller sets those forces itself (and a position preload would fight it).
        settle: time [s] the robot holds still at the end of each command.
        reset_settle: time [s] of the settling phase of :meth:`Simulator.reset`.
        load_distribution: run the onboard weight-distribution controller
            (:class:`~athlete_opt.sim.controllers.LoadDistributor`): the legs carry the load as
            the best contact-force distribution (``stability.contact_forces`` on the measured
            stance, within ~5 % of its largest utilisation when settled) instead of as stiff
            springs would, through a joint-torque feedforward corrected by force feedback, and
            the controllers shift the weight off a foot before lifting it. Off: pure PD servos
            (the load settles to the compliant distribution, ~1.25-1.45x the best torque with a
            leg lifted, and the joints sag by ``tau / kp``).
        load_rate: how often [Hz] the desired distribution is recomputed (and whenever the set
            of feet on the ground changes).
        load_gain: fraction of the internal-force error the distribution controller corrects
            per control tick (first-order lag of time constant ``tick / load_gain``).
        load_filter: time constant [s] with which the commanded distribution follows the
            desired one (a smooth load transfer when feet join or leave the support).
        load_mu: friction coefficient [-] the desired distribution assumes (the planner's
            conservative 0.5 by default).
        unload_force: sensed force [N] below which a foot leaves the distribution
            controller's contact set and a foot being unloaded before a lift (weight shift)
            counts as unloaded; the desired distribution gives every supporting foot at least
            twice this.
        unload_time: longest wait [s] for that weight shift before the leg is lifted anyway.
        max_duration: cap [s] on the simulated time of one command (its planned duration,
            settle included) and of one ``hold``: a longer one raises ``InvalidInput`` before
            anything moves (:mod:`athlete_opt.sim.bounds`), so no call simulates more than
            this plus the monitor's 30 s time-out.

    Raises:
        InvalidInput: a threshold that is not a finite number of the right sign.
    """

    tilt: float = 0.35
    fall_speed: float = 0.05
    slip: float = 0.03
    torque_grace: float = 0.3
    yield_tolerance: float = 0.02
    tracking: float = 0.2
    tracking_grace: float = 0.5
    final_tracking: float = 0.05
    foot: float = 0.03
    touch_force: float = 300.0
    splay: float = 0.015
    settle: float = 0.5
    reset_settle: float = 1.0
    load_distribution: bool = True
    load_rate: float = 5.0
    load_gain: float = 0.05
    load_filter: float = 0.2
    load_mu: float = 0.5
    unload_force: float = 100.0
    unload_time: float = 2.0
    max_duration: float = 600.0

    def __post_init__(self) -> None:
        for name in (
            "tilt",
            "fall_speed",
            "slip",
            "torque_grace",
            "yield_tolerance",
            "tracking",
            "tracking_grace",
            "final_tracking",
            "foot",
            "touch_force",
            "splay",
            "settle",
            "reset_settle",
            "load_rate",
            "load_gain",
            "load_filter",
            "load_mu",
            "unload_force",
            "unload_time",
            "max_duration",
        ):
            v = getattr(self, name)
            ok = isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
            if not ok or not math.isfinite(float(v)) or float(v) < 0.0:
                raise InvalidInput(f"Limits.{name} must be a finite number >= 0, got {v!r}")
        if not isinstance(self.load_distribution, (bool, np.bool_)):
            raise InvalidInput(
                f"Limits.load_distribution must be True or False, got {self.load_distribution!r}"
            )
        if self.load_rate <= 0.0 or not 0.0 < self.load_gain <= 1.0:
            raise InvalidInput(
                f"Limits.load_rate must be > 0 [Hz] and load_gain in (0, 1], got "
                f"{self.load_rate!r} and {self.load_gain!r}"
            )
        if self.unload_force >= self.touch_force:
            raise InvalidInput(
                f"Limits.unload_force ({self.unload_force} N) must be below touch_force "
                f"({self.touch_force} N): the contact set needs the hysteresis"
            )


class Simulator:
    """The ATHLETE robot in simulation: dynamics, contacts, servos, sensing and faults.

    Args:
        robot: the robot model (the simulator works on its own copy of the Pinocchio model).
        terrain: the ground truth (fully known).
        dt: integration step [s], in (0, 0.002]; 1 ms (default), 2 ms also stable (about
            twice the speed).
        seed: seed of every random draw (wheel radii, steering errors, sensor drift, command
            failures, camera noise, satellite error); ``None`` is not reproducible.
        faults: force-sensor drift / refusal / random failure settings (the simulator keeps this
            object: ``sim.faults.inject_refusal(n)`` works). Default ``Faults()``.
        gap: the reality gap (default ``RealityGap()``; ``RealityGap.none()`` for a perfect
            robot).
        gains: servo gains (default ``ServoGains()``).
        contact: contact parameters (default ``ContactParams()``).
        limits: monitor thresholds (default ``Limits()``).
        cameras: the stereo cameras (default ``Cameras()``).
        control_rate: onboard controller rate [Hz] (a multiple of ``telemetry_rate``; ``1 / dt``
            must be a multiple of it).
        telemetry_rate: telemetry sampling rate [Hz].

    Raises:
        InvalidInput: a bad argument (the message says which and what to change).
    """

    def __init__(
        self,
        robot: AthleteModel,
        terrain: Terrain,
        dt: float = 1e-3,
        seed: int | None = 0,
        faults: Faults | None = None,
        gap: RealityGap | None = None,
        gains: ServoGains | None = None,
        contact: ContactParams | None = None,
        limits: Limits | None = None,
        cameras: Cameras | None = None,
        control_rate: float = 100.0,
        telemetry_rate: float = 20.0,
    ) -> None:
        if not isinstance(robot, AthleteModel):
            raise InvalidInput(f"robot must be an AthleteModel, got {type(robot).__name__}")
        if not is_number(dt) or not 0.0 < dt <= 0.002:
            raise InvalidInput(
                f"dt must be in (0, 0.002] s (the contact model is unstable beyond), got {dt!r}"
            )
        steps = 1.0 / (dt * control_rate)
        if control_rate <= 0 or abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            raise InvalidInput(
                f"control_rate {control_rate!r} Hz must divide 1/dt = {1 / dt:g} Hz evenly"
            )
        ticks = control_rate / telemetry_rate if telemetry_rate > 0 else 0.5
        if abs(ticks - round(ticks)) > 1e-6 or round(ticks) < 1:
            raise InvalidInput(
                f"telemetry_rate {telemetry_rate!r} Hz must divide control_rate {control_rate:g} Hz"
            )
        if seed is not None and (
            isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0
        ):
            raise InvalidInput(f"seed must be an integer >= 0 or None, got {seed!r}")
        for name, val, typ in (
            ("faults", faults, Faults),
            ("gap", gap, RealityGap),
            ("gains", gains, ServoGains),
            ("contact", contact, ContactParams),
            ("limits", limits, Limits),
            ("cameras", cameras, Cameras),
        ):
            if val is not None and not isinstance(val, typ):
                raise InvalidInput(f"{name} must be a {typ.__name__}, got {type(val).__name__}")
        self.robot = robot
        self.terrain = terrain
        self.dt = float(dt)
        self.seed = seed
        self.faults = faults if faults is not None else Faults()
        self.gap = gap if gap is not None else RealityGap()
        self.limits = limits if limits is not None else Limits()
        self.cameras = cameras if cameras is not None else Cameras()
        self.contact_params = contact if contact is not None else ContactParams()
        self.ground = HeightField(terrain, self.gap.slippery_friction)
        self._bounds = terrain.bounds
        self._substeps = int(round(steps))
        self.tick = self._substeps * self.dt
        self._tele_every = int(round(ticks))
        self._tip_every = max(1, int(round(0.02 / self.tick)))
        self.telemetry_rate = float(telemetry_rate)

        seeds = np.random.SeedSequence(seed).spawn(6)
        g_gap = np.random.default_rng(seeds[0])
        self._rng_faults = np.random.default_rng(seeds[1])
        self._rng_fail = np.random.default_rng(seeds[2])
        self._rng_sense = np.random.default_rng(seeds[3])
        self._seed_satellite = seeds[4]
        self.wheel_radius = robot.leg.wheel_radius
        self.wheel_radii = self.wheel_radius * (
            1.0 + self.gap.wheel_radius_error * g_gap.standard_normal(6)
        )
        self.steering_error = self.gap.steering_error * g_gap.standard_normal(6)
        self._drift_signs = np.where(g_gap.random(6) < 0.5, -1.0, 1.0)

        self._model = pin.Model(robot.model)
        self._data = self._model.createData()
        self._kdata = self._model.createData()
        self.servos = Servos(robot, gains if gains is not None else ServoGains(), self.dt)
        # the servo references never leave the URDF position limits, whatever a controller asks
        # (defence in depth behind bounds.check_command); the wheels (revolute joints with a
        # +-1e4 rad placeholder range, continuous in effect) are not clipped
        lo = np.asarray(robot.model.lowerPositionLimit[7:], dtype=float).copy()
        hi = np.asarray(robot.model.upperPositionLimit[7:], dtype=float).copy()
        wheel = (hi - lo) > 100.0
        lo[wheel], hi[wheel] = -np.inf, np.inf
        self._ref_lo, self._ref_hi = lo, hi
        self.contacts = WheelContacts(self.ground, self.wheel_radii, self.contact_params)
        self.contacts.set_dt(self.dt)
        self._wheel_jids = [robot.joint_id(f"leg{i}_wheel") for i in range(6)]
        self._ankle_jids = [robot.joint_id(f"leg{i}_ankle_roll") for i in range(6)]
        self._foot_fids = [robot.frame_id(f"leg{i}_foot") for i in range(6)]
        self._fext = pin.StdVec_Force()
        for _ in range(self._model.njoints):
            self._fext.append(pin.Force.Zero())
        self._tau = np.zeros(self._model.nv)
        self._bind()
        self.mass = float(robot.mass)
        self.weight = self.mass * _G
        chassis_r = self._chassis_r = 1.15
        ang = np.linspace(0.0, 2.0 * math.pi, 12, endpoint=False)
        self._chassis_pts = np.column_stack(
            [chassis_r * np.cos(ang), chassis_r * np.sin(ang), np.full(12, -0.175)]
        )
        lim = self.limits
        self.loads = LoadDistributor(
            self,
            rate=lim.load_rate,
            gain=lim.load_gain,
            filter_time=lim.load_filter,
            mu=lim.load_mu,
            min_normal=2.0 * lim.unload_force,
            touch_force=lim.touch_force,
            release_force=lim.unload_force,
        )
        self._ready = False
        self._ratio = np.zeros(self._model.nv - 6)
        self._events: list[tuple[float, str]] = []
        # the stance shape (foot offsets in the level chassis frame) consecutive rolls keep
        self.roll_shape: np.ndarray | None = None
        self._meas: Measurement | None = None

    # ------------------------------------------------------------------ state
    @property
    def q(self) -> np.ndarray:
        """Current configuration ``(nq,)`` (a copy)."""
        self._need_reset()
        return self._q.copy()

    @property
    def t(self) -> float:
        """Simulated time [s] since the last reset."""
        return self._t

    @property
    def tau_ff(self) -> np.ndarray:
        """Current servo torque feedforward ``(42,)`` [N m] (a copy), in the order of ``v[6:]``.

        The weight-distribution controller's (zero with ``limits.load_distribution`` off). The
        servos apply ``sat(kp (q_ref - q) + kd (v_ref - v) + tau_ff)``, so a joint stands
        ``(tau - tau_ff) / kp`` short of its reference.
        """
        self._need_reset()
        return self._tau_ff.copy()

    @property
    def q_ref(self) -> np.ndarray:
        """Current joint references ``(42,)`` [rad] (a copy), in the order of ``v[6:]``."""
        self._need_reset()
        return self._qref.copy()

    @property
    def last_torque_ratio(self) -> np.ndarray:
        """Largest ``|tau| / limit`` ``(42,)`` [-] of each joint over the last command or hold.

        In the order of ``v[6:]`` (``servos.leg_slices`` picks a leg's joints); every control
        tick counts (``ExecutionResult.max_torque_ratio`` is its maximum). Zeros before the
        first command.
        """
        return self._ratio.copy()

    def _need_reset(self) -> None:
        if not self._ready:
            raise InvalidInput("call Simulator.reset(stance) before running the simulator")

    def event(self, text: str) -> None:
        """Log a notable event at the current time (controllers use it)."""
        self._events.append((round(self._t, 4), text))

    def ground_normals(self) -> np.ndarray:
        """Terrain normals ``(6, 3)`` under the wheels (what the robot's local map tells it)."""
        return self.contacts.normals

    def sensed(self, leg: int) -> float:
        """Force-sensor reading of ``leg`` now [N] (true normal force + drift bias)."""
        return float(self.contacts.normal_force(leg) + self.faults.bias[leg])

    def sensed_forces(self) -> np.ndarray:
        """Force-sensor readings ``(6,)`` [N] now (true normal forces + drift biases)."""
        return self.contacts.normal_forces + self.faults.bias

    def tau_measured(self) -> np.ndarray:
        """Joint torques ``(42,)`` [N m] the servos applied over the last step (a copy)."""
        return self._tau_applied.copy()

    @property
    def load_distribution(self) -> bool:
        """Whether the weight-distribution controller runs (``limits.load_distribution``)."""
        return bool(self.limits.load_distribution)

    def measure(self) -> Measurement:
        """What the onboard controller measures now (cached within a control tick)."""
        if self._meas is not None:
            return self._meas
        m, d = self._model, self._kdata
        q, v = self._q, self._v
        pin.forwardKinematics(m, d, q)
        base = pin.SE3(self._k_base)
        update = pin.updateFramePlacement
        for f in self._foot_fids:
            update(m, d, f)
        feet = np.array(self._k_feet)  # views of the six foot frames' translations
        ankles = np.array(self._k_ankles)  # and of the ankles' rotations
        headings = np.array([math.atan2(r[1][2], r[0][2]) for r in ankles.tolist()])
        axles = ankles[:, :, 1].copy()
        com = pin.centerOfMass(m, d, pin.KinematicLevel.POSITION, True)  # on the FK above
        sensed = self.contacts.normal_forces + self.faults.bias
        rot = base.rotation
        self._meas = Measurement(
            base=base,
            rpy=rpy_of(rot),
            feet=feet,
            headings=headings,
            axles=axles,
            sensed=sensed,
            com=np.array(com),
            base_velocity=rot @ v[:3],
            base_rate=rot @ v[3:6],
        )
        return self._meas

    def state(self) -> RobotState:
        """The robot now (ground truth).

        Raises:
            InvalidInput: before the first :meth:`reset`.
        """
        self._need_reset()
        m = self.measure()
        tau = np.zeros(self._model.nv)
        tau[6:] = self._tau_applied
        forces = self.contacts.forces
        return RobotState(
            t=self._t,
            q=self._q.copy(),
            v=self._v.copy(),
            base=m.base,
            base_rpy=m.rpy,
            feet=m.feet,
            contacts=self.contacts.normal_forces > self.contact_params.contact_threshold,
            contact_forces=forces,
            sensed_forces=self.contacts.normal_forces + self.faults.bias,
            tau=tau,
            com=m.com,
            robot=self.robot,
        )

    # ------------------------------------------------------------------ copies
    _BOUND = (
        "_k_base",
        "_k_feet",
        "_k_ankles",
        "_wheel_m",
        "_wheel_v",
        "_wheel_f",
        "_kernel",
        "_servo_tick",
        "_servo_buf",
        "_kernel_prm",
        "_qb",
        "_vb",
        "_dv",
    )
    """Attributes that point into Pinocchio's data or the kernel's buffers (rebuilt, not copied)."""

    def _bind(self) -> None:
        """Tie the tight loop to this simulator's own Pinocchio data, forces and torques.

        References into ``_data`` and ``_fext`` for the contacts, views into the measurement
        data (``_kdata``) that measure() reads after its kinematics, the compiled step and the
        servo tick on ``_tau``.
        """
        self._k_base = self._kdata.oMi[1]
        self._k_feet = [self._kdata.oMf[f].translation for f in self._foot_fids]
        self._k_ankles = [self._kdata.oMi[j].rotation for j in self._ankle_jids]
        self._wheel_m = [self._data.oMi[j] for j in self._wheel_jids]
        self._wheel_v = [self._data.v[j] for j in self._wheel_jids]
        self._wheel_f = [self._fext[j] for j in self._wheel_jids]
        self.contacts.bind(self._wheel_m, self._wheel_v, self._wheel_f)
        self._kernel, self._servo_tick = self._make_kernel()

    def __deepcopy__(self, memo: dict) -> Simulator:
        """An independent simulator in the same state (``copy.deepcopy``).

        The robot model and the terrain (read-only) are shared; everything else is copied and
        the copy's tight loop (contacts, compiled step, servo tick) is bound to its own
        Pinocchio data, so both run on, bitwise alike, without touching each other.
        """
        memo[id(self.robot)] = self.robot
        memo[id(self.terrain)] = self.terrain
        new = type(self).__new__(type(self))
        memo[id(self)] = new
        state = {k: v for k, v in self.__dict__.items() if k not in self._BOUND}
        new.__dict__.update(copy.deepcopy(state, memo))
        new._bind()
        return new

    def __reduce_ex__(self, protocol: object) -> tuple:
        """Refuse pickling and shallow copies (they would share or lose Pinocchio's memory).

        Raises:
            NotCopyable: always; the message says to use ``copy.deepcopy`` or a new Simulator.
        """
        raise NotCopyable(
            "a Simulator cannot be pickled or shallow-copied (its loop reads Pinocchio's data in "
            "place and the robot's collision data does not pickle): use copy.deepcopy(sim) for "
            "an independent copy in this process, or build a new Simulator and reset it"
        )

    # ------------------------------------------------------------------ physics
    def _make_kernel(self) -> tuple[PhysicsKernel | None, ServoTick]:
        """The compiled step on this simulator's buffers, and the servo tick.

        The step is None when Pinocchio's memory is not laid out as it reads it: the law on
        floats then runs.
        """
        m, srv, cont = self._model, self.servos, self.contacts
        nj = m.nv - 6
        self._qb, self._vb, self._dv = np.zeros(m.nq), np.zeros(m.nv), np.zeros(m.nv)
        buf = self._servo_buf = np.zeros(6 * nj + 1)
        buf[2 * nj : 6 * nj] = np.concatenate(
            [srv.kp, srv.kp * self.dt + srv.kd, srv.limit, -srv.limit]
        )
        servo = ServoTick(srv, self.dt, self._tau, buf[: 2 * nj].reshape(2, nj))
        prm = np.array([*cont._prm, self.dt, *cont.radii])
        self._kernel_prm = prm
        try:
            kern = PhysicsKernel(
                m,
                self._data,
                self._fext,
                self._wheel_jids,
                prm,
                buf,
                self._qb,
                self._vb,
                self._tau,
                cont._states,
                cont._cache,
            )
        except ValueError as err:  # another Pinocchio build: the same law, slower
            warnings.warn(
                f"{err}: the simulator runs the contact law on Python floats (about half the "
                "speed of the compiled step, the same physics)",
                RuntimeWarning,
                stacklevel=3,
            )
            kern = None
        return kern, servo

    def _update_feedforward(self) -> None:
        """One tick of the onboard weight distribution (``limits.load_distribution``)."""
        if self.limits.load_distribution:
            self.loads.update()

    def _advance(self, qa: np.ndarray, qb: np.ndarray, crane: tuple | None = None) -> None:
        """Integrate one control tick with the references ramping from ``qa`` to ``qb``.

        With the compiled step (``self._kernel``, the default) :meth:`_advance_compiled`;
        otherwise (the reference loop, and the fallback) per physics step one forward
        kinematics, the contact law on Python floats through numpy views of the wheels'
        placements, velocities and external forces in Pinocchio's data
        (:meth:`WheelContacts.step`), the servo law on preallocated arrays with its per-tick
        part set once (:class:`~athlete_opt.sim.servos.ServoTick`), ABA (world convention)
        and the semi-implicit Euler step.
        """
        if self._kernel is not None:
            self._advance_compiled(qa, qb, crane)
            return
        m, d = self._model, self._data
        dt = self.dt
        n = self._substeps
        q, v = self._q, self._v
        fext = self._fext
        srv = self.servos
        cont = self.contacts
        contact_step = cont.step
        fk, aba, integrate = pin.forwardKinematics, pin.aba, pin.integrate
        world = pin.Convention.WORLD
        servo = self._servo_tick
        servo.start(qa, (qb - qa) / n, (qb - qa) / (n * dt), self._tau_ff)
        torque = servo.torque
        sat = servo.saturated
        tau = self._tau
        a = self._acc
        for k in range(1, n + 1):
            fk(m, d, q, v)
            contact_step()
            if crane is not None:
                fext[1] = self._crane_wrench(q, v, *crane)
            any_sat = torque(k, q, v)
            if any_sat or self._any_sat:
                if not np.array_equal(sat, self._sat):
                    self._arm[6:] = np.where(sat, 0.0, srv.armature)
                    m.armature = self._arm
                    self._sat = sat.copy()
                self._any_sat = any_sat
            a = aba(m, d, q, v, tau, fext, world)
            v = v + dt * a
            q = integrate(m, q, dt * v)
            if any_sat or self._sat_time_any:
                self._sat_time = (self._sat_time + dt) * sat
                self._sat_time_any = any_sat
            if cont.any_sliding:
                cont.add_slide(self._slide, dt)
        self._end_tick(a, q, v, crane is not None)

    def _advance_compiled(self, qa: np.ndarray, qb: np.ndarray, crane: tuple | None) -> None:
        """:meth:`_advance` with the contact and servo laws in the compiled step.

        The same operations as the loop on floats (to rounding), on fixed buffers: ``q`` and
        ``v`` are updated in place (copied out at the end of the tick), the kernel reads the
        wheels' placements and velocities from Pinocchio's data and writes the external
        forces and the torques where ABA reads them.
        """
        m, d = self._model, self._data
        dt = self.dt
        n = self._substeps
        q, v, dv = self._qb, self._vb, self._dv
        q[:] = self._q
        v[:] = self._v
        fext = self._fext
        srv = self.servos
        cont = self.contacts
        kern = self._kernel
        kstep = kern.step
        flags = kern.flags
        sat = kern.saturated
        fk, aba, integrate = pin.forwardKinematics, pin.aba, pin.integrate
        multiply = np.multiply
        world = pin.Convention.WORLD
        self._servo_tick.start(qa, (qb - qa) / n, (qb - qa) / (n * dt), self._tau_ff)
        buf = self._servo_buf
        last = buf.shape[0] - 1
        tau = self._tau
        a = self._acc
        for k in range(1, n + 1):
            fk(m, d, q, v)
            buf[last] = k
            kstep(cont)
            if crane is not None:
                fext[1] = self._crane_wrench(q, v, *crane)
            any_sat = flags[1] != 0.0
            if any_sat or self._any_sat:
                if not np.array_equal(sat, self._sat):
                    self._arm[6:] = np.where(sat, 0.0, srv.armature)
                    m.armature = self._arm
                    self._sat = sat != 0.0
                self._any_sat = any_sat
            a = aba(m, d, q, v, tau, fext, world)
            multiply(a, dt, out=dv)
            v += dv
            multiply(v, dt, out=dv)
            q[:] = integrate(m, q, dv)
            if any_sat or self._sat_time_any:
                self._sat_time = (self._sat_time + dt) * sat
                self._sat_time_any = any_sat
            if flags[2] != 0.0:
                cont.add_slide(self._slide, dt)
        self._end_tick(a, q.copy(), v.copy(), crane is not None)

    def _end_tick(self, a: np.ndarray, q: np.ndarray, v: np.ndarray, crane: bool) -> None:
        """The state after a tick's steps, the torques the servos applied over the last."""
        if crane:
            self._fext[1] = pin.Force.Zero()
        lim = self.servos.limit
        applied = self._tau[6:] - self._arm[6:] * a[6:]
        np.minimum(applied, lim, out=applied)
        self._tau_applied = np.maximum(applied, -lim, out=applied)
        self._acc = a
        self._q, self._v = q, v
        self._t += self._substeps * self.dt
        self._meas = None

    def _crane_wrench(
        self, q: np.ndarray, v: np.ndarray, p0: np.ndarray, r0: np.ndarray, strength: float
    ) -> pin.Force:
        """Spring-damper holding the chassis at ``(p0, r0)`` (local frame wrench)."""
        r = pin.Quaternion(q[3:7]).matrix()
        p = q[:3]
        k, c = 4e5 * strength, 4e4 * strength
        kr, cr = 4e5 * strength, 4e4 * strength
        f_world = -k * (p - p0) - c * (r @ v[:3])
        m_world = -kr * (r0 @ pin.log3(r0.T @ r)) - cr * (r @ v[3:6])
        return pin.Force(r.T @ f_world, r.T @ m_world)

    # ------------------------------------------------------------------ reset
    def reset(self, stance: Stance) -> RobotState:
        """Place the robot in ``stance``, at rest, and let the contacts settle.

        The robot is put at the stance's configuration (wheels touching the ground at zero
        penetration) and held by a virtual crane on the chassis (a stiff spring-damper on its
        pose) for the first 35 % of ``limits.reset_settle``, while the contacts and servos
        settle; the crane then fades out linearly until 70 %, so the ground takes the weight
        gently. With ``limits.load_distribution`` the weight-distribution controller starts
        from the best force distribution of the stance (its feet that touch the ground) and
        runs from the moment the crane starts to let go; without it the loaded feet are then
        preloaded outward by ``limits.splay`` (until 90 %). The robot stands free for the
        rest. The clock then restarts at 0, the servo references are the stance's joint
        angles (plus the preload, without the weight-distribution controller) and the fault
        state is cleared. A stance that cannot stand (its centre of mass outside the support
        polygon) falls when the crane lets go: the next ``hold`` or command reports
        ``TIPPED``.

        Returns:
            The settled state.

        Raises:
            InvalidInput: ``stance`` is not a Stance of this robot, or a wheel is more than
                5 cm inside the terrain.
            OffMap: a wheel or the chassis of ``stance`` is not over the terrain map.
        """
        if not isinstance(stance, Stance):
            raise InvalidInput(f"reset needs a Stance, got {type(stance).__name__}")
        if stance.q.shape != (self._model.nq,):
            raise InvalidInput(f"stance.q has shape {stance.q.shape}, expected ({self._model.nq},)")
        q = np.array(stance.q, dtype=float)
        self.roll_shape = None
        pin.forwardKinematics(self._model, self._kdata, q)
        hom = np.array([self._kdata.oMi[j].homogeneous for j in self._wheel_jids])
        low = hom[:, :3, 3].copy()
        low[:, 2] -= self.wheel_radii
        pen = self.ground.height(low[:, 0], low[:, 1]) - low[:, 2]
        pts = np.vstack([low[:, :2], q[:2]])
        lost = off_map(self.terrain, pts)
        if lost.size:
            i = int(lost[0])
            what = f"wheel {i}" if i < 6 else "the chassis"
            raise OffMap(
                f"{what} of the stance, at {np.round(pts[i], 2).tolist()} m, "
                f"is off the terrain map ({describe_bounds(self.terrain)}): reset on a stance "
                "the map covers"
            )
        if np.max(pen) > 0.05:
            i = int(np.argmax(pen))
            raise InvalidInput(
                f"wheel {i} of the stance is {pen[i]:.3f} m inside the terrain; place the feet on "
                "the ground (robot.nominal_stance / Stance.from_feet with terrain heights)"
            )
        self._q = q
        self._v = np.zeros(self._model.nv)
        self._qref = np.clip(q[7:], self._ref_lo, self._ref_hi)
        self._tau[:] = 0.0
        self._acc = np.zeros(self._model.nv)
        self._tau_applied = np.zeros(self._model.nv - 6)
        self.loads.reset()
        self._arm = np.zeros(self._model.nv)
        self._arm[6:] = self.servos.armature
        self._model.armature = self._arm
        self._sat = np.zeros(self._model.nv - 6, dtype=bool)
        self._any_sat = False
        self._sat_time = np.zeros(self._model.nv - 6)
        self._sat_time_any = False
        self._slide = np.zeros(6)
        self.contacts.reset()
        for f in self._wheel_f:
            f.vector[:] = 0.0
        self.faults._reset()
        if self.limits.load_distribution:  # the feet of the stance that touch the ground
            self.loads.prime(q, stance.contacts & (pen > -0.02), stance.normals)
        self._tau_ff = self.loads.tau_ff
        self._t = 0.0
        self._meas = None
        self._tipped = False
        self._tip_reason = ""
        self._falling = 0.0
        self._ready = True
        p0 = q[:3].copy()
        r0 = pin.Quaternion(q[3:7]).matrix()
        n = max(1, int(round(self.limits.reset_settle / self.tick)))
        splayed = self._splayed_refs(stance)
        for k in range(n):
            strength = min(1.0, max(0.0, 2.0 - 2.85 * (k + 1) / n))  # 1 until 35 %, 0 at 70 %
            w = min(1.0, max(0.0, (k + 1 - 0.7 * n) / (0.2 * n)))  # preload from 70 to 90 %
            qb = (1.0 - w) * q[7:] + w * splayed
            np.clip(qb, self._ref_lo, self._ref_hi, out=qb)
            if strength < 1.0:
                self._update_feedforward()
            self._advance(self._qref, qb, (p0, r0, strength) if strength > 0 else None)
            self._qref = qb
            if strength < 0.5:
                why = self._tipping(k % self._tip_every == 0)
                if why is not None:  # an unstable stance: it fell when the crane let go
                    self._tipped = True
                    self._tip_reason = f"{why}, during reset"
                    break
        self._t = 0.0
        self._slide[:] = 0.0
        self._sat_time[:] = 0.0
        self._events = []
        self._meas = None
        return self.state()

    def _splayed_refs(self, stance: Stance) -> np.ndarray:
        """Joint references of ``stance`` with each contact foot ``limits.splay`` outward."""
        ref = stance.q[7:].copy()
        c = stance.chassis.translation
        if self._splay <= 0:
            return ref
        for i in range(6):
            if not stance.contacts[i]:
                continue
            r = stance.feet[i, :2] - c[:2]
            if np.linalg.norm(r) < 1e-6:
                continue
            tgt = stance.feet[i] + np.r_[self._splay * r / np.linalg.norm(r), 0.0]
            cols = self.servos.leg_slices[i]
            q, _, ok = leg_ik(self, i, stance.chassis, tgt, self._heading_of(stance, i), ref[cols])
            if ok[0]:
                ref[cols] = q[0]
        return ref

    def _heading_of(self, stance: Stance, leg: int) -> float:
        pin.forwardKinematics(self._model, self._kdata, stance.q)
        r = self._kdata.oMi[self._ankle_jids[leg]].rotation
        return math.atan2(r[1, 2], r[0, 2])

    # ------------------------------------------------------------------ running commands
    def hold(self, duration: float) -> ExecutionResult:
        """Servo to the current joint references for ``duration`` [s] of simulated time.

        Raises:
            InvalidInput: ``duration`` is not a finite number >= 0, is longer than
                ``limits.max_duration``, or no reset yet.
        """
        self._need_reset()
        if not is_number(duration) or not math.isfinite(duration) or duration < 0:
            raise InvalidInput(f"hold duration must be a finite number >= 0 [s], got {duration!r}")
        check_duration(f"hold({duration:g})", float(duration), self.limits.max_duration)
        if self._tipped:
            return self._immediate(
                Status.TIPPED, None, f"the robot has tipped over ({self._tip_reason}); reset()"
            )
        return self._run(HoldController(float(duration)), None)

    def execute(self, command: Command) -> ExecutionResult:
        """Execute one command of the dictionary with the onboard controllers and the physics.

        * ``JointMove``: tracked as given (legs not listed hold), then a settle period.
        * ``Step``: lift the foot straight up by ``lift_height`` above the higher of start and
          target, move it over, put it down with touch-down detection, load it.
        * ``ShiftChassis``: the loaded legs' IK along a minimum-jerk chassis path, feet fixed.
        * ``Rotate``: up to 5 deg a chassis twist with the feet fixed; beyond, the wheels steer
          tangent to their circles about the chassis centre and roll (feet cannot stay fixed for
          big yaws).
        * ``Roll``: steer, roll with active compliance, lift/put down legs per the schedule.
        * ``Recalibrate``: lift each listed leg 10 cm in turn, re-zero its force sensor at the
          top (0.5 s pause), put it down; clears the refusal fault of those legs. A leg that
          starts in the air searches for the ground up to 0.6 m below (the way to put down a
          foot an aborted command left up).

        Before anything moves the command is checked (:mod:`athlete_opt.sim.bounds`): joint
        targets beyond the URDF limits, absurd lengths or yaws, and a planned duration beyond
        ``limits.max_duration`` raise ``InvalidInput``; a step or roll that would end off the
        terrain map returns ``OFF_MAP`` without moving. A wheel that leaves the map while the
        command runs aborts it (``OFF_MAP``, after the settle period).

        Returns:
            The :class:`ExecutionResult`; a refused command (sensor drift), one the onboard IK
            cannot follow or one that would end off the map returns at once without moving.

        Raises:
            InvalidInput: not a command, a command refused by the checks above, or no reset
                yet.
        """
        self._need_reset()
        if not isinstance(command, Command):
            raise InvalidInput(f"execute needs a Command, got {type(command).__name__}")
        if self._tipped:
            return self._immediate(
                Status.TIPPED, command, f"the robot has tipped over ({self._tip_reason}); reset()"
            )
        if not isinstance(command, Recalibrate) and self.faults.refusing:
            legs = self.faults.drifted_legs
            return self._immediate(
                Status.REFUSED,
                command,
                f"motors refuse {command.describe()}: force sensor(s) of leg(s) "
                f"{', '.join(map(str, legs))} drifted by "
                f"{', '.join(f'{self.faults.bias[i]:.0f}' for i in legs)} N (> "
                f"{self.faults.refuse_threshold:.0f} N); send Recalibrate",
                legs=legs,
            )
        check_command(self.robot, command, self.limits.max_duration)
        refused = self._refuse_off_map(command)
        if refused is not None:
            return self._immediate(Status.OFF_MAP, command, refused)
        ctrl = self._controller(command)
        fail_at = None
        if self.faults.failure_probability > 0.0 and not isinstance(command, Recalibrate):
            if self._rng_fail.random() < self.faults.failure_probability:
                fail_at = float(self._rng_fail.uniform(0.1, 0.9))
        res = self._run(ctrl, command, fail_at=fail_at)
        if not isinstance(command, Recalibrate) and res.duration > 0.0:
            self.faults._after_command(self._rng_faults, self._drift_signs)
        return res

    def _refuse_off_map(self, c: Command) -> str | None:
        """Why a step or roll would end off the map (then it does not start), or None."""
        m = self.measure()
        if isinstance(c, Step):
            pts = np.asarray(c.target[:2], dtype=float)[None]
        elif isinstance(c, Roll):
            r = m.feet[:, :2] - m.base.translation[:2]
            cz, sz = math.cos(c.dyaw), math.sin(c.dyaw)
            r = r @ np.array([[cz, sz], [-sz, cz]])
            pts = (
                m.base.translation[:2]
                + c.distance * np.array([math.cos(c.heading), math.sin(c.heading)])
                + r
            )
        else:
            if isinstance(c, Rotate):
                r = float(np.max(np.linalg.norm(m.feet[:, :2] - m.base.translation[:2], axis=1)))
                t = roll_duration(0.0, c.dyaw, r, RollController.max_speed)
                check_duration(c.describe(), t, self.limits.max_duration)
            return None
        if isinstance(c, Roll):
            r = float(np.max(np.linalg.norm(m.feet[:, :2] - m.base.translation[:2], axis=1)))
            t = roll_duration(c.distance, c.dyaw, r, RollController.max_speed)
            check_duration(c.describe(), t, self.limits.max_duration)
        lost = off_map(self.terrain, pts)
        if not lost.size:
            return None
        i = int(lost[0])
        where = np.round(pts[i], 2).tolist()
        what = "its target" if isinstance(c, Step) else f"wheel {i}"
        return (
            f"{c.describe()} would take {what} to {where} m, off the terrain map "
            f"({describe_bounds(self.terrain)}): nothing moved"
        )

    def _left_map(self) -> str | None:
        """Why the robot has left the terrain map (a wheel over no ground), or None."""
        xmin, xmax, ymin, ymax = self._bounds
        if self.contacts.inside(xmin, xmax, ymin, ymax):  # the wheels' lowest rim points
            return None
        where = self.contacts.point[:, :2]
        lost = off_map(self.terrain, where)
        i = int(lost[0])
        return (
            f"wheel {i} left the terrain map at {np.round(where[i], 2).tolist()} m "
            f"({describe_bounds(self.terrain)}; no ground beyond): command aborted"
        )

    def _controller(self, c: Command) -> Controller:
        lim = self.limits
        if isinstance(c, JointMove):
            return JointMoveController(c, lim.settle, self._unload, lim.touch_force)
        if isinstance(c, Step):
            return StepController(
                c.leg,
                c.target,
                c.lift_height,
                lim.settle,
                lim.touch_force,
                splay=self._splay,
                unload=self._unload,
            )
        if isinstance(c, ShiftChassis):
            return ShiftController(c.delta, 0.0, lim.settle, lim.touch_force)
        if isinstance(c, Rotate):
            if abs(c.dyaw) <= math.radians(5.0):
                return ShiftController(np.zeros(3), c.dyaw, lim.settle, lim.touch_force)
            return RollController(0.0, 0.0, c.dyaw, lim.settle, lim.touch_force)
        if isinstance(c, Roll):
            return RollController(
                c.distance,
                c.heading,
                c.dyaw,
                lim.settle,
                lim.touch_force,
                compliance=c.active_compliance,
                schedule=c.schedule,
                initially_lifted=c.initially_lifted,
                unload=self._unload,
            )
        if isinstance(c, Recalibrate):
            # each leg is lifted 10 cm and put back; a leg in the air (left there by an aborted
            # command) searches for the ground up to 0.6 m below where it was
            air = {leg: self.sensed(leg) < lim.unload_force for leg in c.legs}
            parts: list[Controller] = [
                StepController(
                    leg,
                    None,
                    0.1,
                    0.3,
                    lim.touch_force,
                    search_depth=0.6 if air[leg] else 0.12,
                    pause=0.5,
                    on_apex=self._recalibrate_leg,
                    splay=self._splay,
                    unload=self._unload,
                )
                for leg in c.legs
            ]
            seq = SequenceController(parts)
            return seq
        raise InvalidInput(f"the simulator cannot execute {type(c).__name__} commands")

    @property
    def _splay(self) -> float:
        """The stance preload [m] (only without the weight-distribution controller)."""
        return 0.0 if self.limits.load_distribution else self.limits.splay

    @property
    def _unload(self) -> tuple[float, float] | None:
        """(force [N], longest wait [s]) of the weight shift before a lift, or None (off)."""
        lim = self.limits
        return (lim.unload_force, lim.unload_time) if lim.load_distribution else None

    def _recalibrate_leg(self, leg: int) -> None:
        self.faults._recalibrated((leg,))
        self.event(f"leg {leg} force sensor re-zeroed")

    def _immediate(
        self,
        status: Status,
        command: Command | None,
        message: str,
        legs: tuple[int, ...] = (),
    ) -> ExecutionResult:
        st = self.state()
        self._ratio = np.abs(st.tau[6:]) / self.servos.limit
        return ExecutionResult(
            status=status,
            state=st,
            telemetry=self._telemetry([self._sample()]),
            duration=0.0,
            wall_time=0.0,
            message=message,
            command=command,
            drift=np.zeros(3),
            drift_yaw=0.0,
            slip=np.zeros(6),
            max_torque_ratio=float(np.max(np.abs(st.tau[6:]) / self.servos.limit)),
            events=(),
            legs=tuple(legs),
        )

    # ------------------------------------------------------------------ the loop
    def _sample(self) -> tuple:
        m = self.measure()
        tau = np.zeros(self._model.nv)
        tau[6:] = self._tau_applied
        return (
            self._t,
            m.base.translation.copy(),
            m.rpy.copy(),
            self._q.copy(),
            tau,
            self.contacts.forces,
            self.contacts.normal_forces > self.contact_params.contact_threshold,
            m.feet.copy(),
            m.com.copy(),
        )

    def _telemetry(self, rows: list[tuple]) -> Telemetry:
        cols = list(zip(*rows, strict=True))
        return Telemetry(
            t=np.array(cols[0]),
            base_xyz=np.array(cols[1]),
            base_rpy=np.array(cols[2]),
            q=np.array(cols[3]),
            tau=np.array(cols[4]),
            effort_limit=self.robot.effort_limit,
            contact_forces=np.array(cols[5]),
            contacts=np.array(cols[6]),
            feet=np.array(cols[7]),
            com=np.array(cols[8]),
            rate=self.telemetry_rate,
        )

    def _tipping(self, full: bool) -> str | None:
        """Why the robot has tipped, or None.

        The tilt is checked at every call; with ``full`` also the chassis-ground clearance and
        the centre of mass against the support polygon (the falling timer then advances by
        ``_tip_every`` ticks).
        """
        lim = self.limits
        q = self._q
        x, y, z, qx, qy, qz, qw = q[:7].tolist()
        cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)
        tilt = math.acos(min(1.0, max(-1.0, cos_tilt)))
        if tilt > lim.tilt:
            return f"chassis tilted {math.degrees(tilt):.1f} deg (> {math.degrees(lim.tilt):.0f})"
        if not full:
            return None
        # the chassis rotation's last row (world z of the chassis axes); the rim points lie on
        # a circle of radius r at height h in the chassis frame: none is lower than ``low``
        r20, r21, r22 = 2.0 * (qx * qz - qy * qw), 2.0 * (qy * qz + qx * qw), cos_tilt
        r, h = self._chassis_r, self._chassis_pts[0, 2]
        low = z + r22 * h - r * math.hypot(r20, r21)
        ground = self.ground
        if low < ground.max_height and low < ground.max_height_near(x, y, r - h):  # the points
            rot = pin.Quaternion(q[3:7]).matrix()
            pts = self._chassis_pts @ rot.T + q[:3]
            gap = pts[:, 2] - self.ground.height(pts[:, 0], pts[:, 1])
            if gap.min() < 0.0:
                return f"the chassis hit the ground ({-gap.min():.3f} m deep)"
        thr = self.contact_params.contact_threshold
        if not self.contacts.any_loaded(thr):
            return None
        v0, v1, v2, w0, w1, w2 = self._v[:6].tolist()
        sink = r20 * v0 + r21 * v1 + r22 * v2
        r00, r01, r02 = (
            1.0 - 2.0 * (qy * qy + qz * qz),
            2.0 * (qx * qy - qz * qw),
            2.0 * (qx * qz + qy * qw),
        )
        r10, r11, r12 = (
            2.0 * (qx * qy + qz * qw),
            1.0 - 2.0 * (qx * qx + qz * qz),
            2.0 * (qy * qz - qx * qw),
        )
        rate = math.hypot(r00 * w0 + r01 * w1 + r02 * w2, r10 * w0 + r11 * w1 + r12 * w2)
        falling = sink < -lim.fall_speed or rate > lim.fall_speed
        if not falling:  # the support margin matters only while the chassis falls
            self._falling = 0.0
            return None
        fn = self.contacts.fn
        loaded = [i for i in range(6) if fn[i] > thr]
        com = pin.centerOfMass(self._model, self._kdata, q)[:2]
        pts2 = np.array([self.contacts.point[i][:2] for i in loaded])
        poly = support_polygon(pts2)
        if len(poly) >= 3:
            margin = signed_distance(poly, com)
        elif len(poly) == 2:  # a line of support: distance to the segment
            a, b = poly
            t = float(np.clip(np.dot(com - a, b - a) / max(np.dot(b - a, b - a), 1e-12), 0, 1))
            margin = -float(np.linalg.norm(com - (a + t * (b - a))))
        else:
            margin = -float(np.linalg.norm(poly[0] - com))
        if margin < -0.02 and falling:
            self._falling += self._tip_every * self.tick
            if self._falling >= 0.1 - 1e-9:
                return (
                    f"the centre of mass is {-margin:.2f} m outside the support polygon of "
                    f"legs {loaded} and the chassis is falling (tilt {math.degrees(tilt):.1f} deg)"
                )
        else:
            self._falling = 0.0
        return None

    def _run(
        self,
        ctrl: Controller,
        command: Command | None,
        fail_at: float | None = None,
    ) -> ExecutionResult:
        wall0 = time.perf_counter()
        lim = self.limits
        t_start = self._t
        self._events = []
        self._slide[:] = 0.0
        self._falling = 0.0
        self._meas = None
        self.loads.unload.clear()
        m0 = self.measure()
        base0, yaw0 = m0.base.translation.copy(), float(m0.rpy[2])
        rows = [self._sample()]
        shape = self.roll_shape
        err = ctrl.start(self)
        if err is not None:
            return self._immediate(Status.UNREACHABLE, command, err)
        if ctrl.nominal_duration > lim.max_duration:  # refused: undo what start() planned
            self.roll_shape = shape
            self.loads.unload.clear()
            self._events = []
            what = command.describe() if command is not None else "hold"
            check_duration(what, ctrl.nominal_duration, lim.max_duration)
        status, message = Status.OK, ""
        ratio = np.zeros(self._model.nv - 6)  # per joint, max |tau| / limit over the command
        self._ratio = ratio
        inv_limit = 1.0 / self.servos.limit
        track_time = 0.0
        k = 0
        legs = self.servos.leg_slices.ravel()
        t_fail = None if fail_at is None else fail_at * ctrl.nominal_duration
        time_out = ctrl.nominal_duration + 30.0
        ref_step = self.servos.vlim * self.tick
        neg_step = -ref_step
        aborted = False
        cmd_ref = self._qref
        # servos saturated before the command: they abort it only if they yield further
        pre_sat = self._sat_time > 0.0
        err0 = np.abs(self._qref - self._q[7:])
        while True:
            tc = self._t - t_start
            if t_fail is not None and tc >= t_fail:
                status = Status.FAILED
                message = (
                    f"random command failure after {tc:.2f} s "
                    f"({100 * fail_at:.0f} % of the nominal {ctrl.nominal_duration:.1f} s)"
                )
                self.event("command failure: motors stopped")
                aborted = True
                break
            ref = ctrl.update(self, tc + self.tick)
            if ref is None:
                break
            qa = self._qref
            qb = ref - qa
            np.minimum(qb, ref_step, out=qb)
            np.maximum(qb, neg_step, out=qb)
            qb += qa
            np.minimum(qb, self._ref_hi, out=qb)
            np.maximum(qb, self._ref_lo, out=qb)
            self._update_feedforward()
            self._advance(qa, qb)
            self._qref = qb
            cmd_ref = ref
            k += 1
            if k % self._tele_every == 0:
                rows.append(self._sample())
            np.maximum(ratio, np.abs(self._tau_applied) * inv_limit, out=ratio)
            full = k % self._tip_every == 0
            why = self._tipping(full)
            if why is None and full:
                lost = self._left_map()
                if lost is not None:
                    status, message = Status.OFF_MAP, lost
                    self.event(lost)
                    aborted = True
                    break
            if why is not None:
                status, message = Status.TIPPED, why
                self._tipped = True
                self._tip_reason = f"{why}, at t = {self._t:.2f} s"
                self.event("tipped: " + why)
                break
            over = self._sat_time > lim.torque_grace
            if over.any() and pre_sat.any():
                worse = np.abs(self._qref - self._q[7:]) > err0 + lim.yield_tolerance
                over &= ~pre_sat | worse
            if over.any():
                j = int(np.argmax(np.where(over, self._sat_time, -1.0)))
                name = self._model.names[j + 2]
                status = Status.TORQUE_LIMIT
                message = (
                    f"{name} saturated at {self.servos.limit[j]:.0f} N m for more than "
                    f"{lim.torque_grace:.2f} s (tracking error "
                    f"{self._qref[j] - self._q[7 + j]:+.3f} rad): command aborted"
                )
                self.event(message)
                aborted = True
                break
            err_now = np.abs(cmd_ref[legs] - self._q[7:][legs])
            track_time = track_time + self.tick if err_now.max() > lim.tracking else 0.0
            if track_time > lim.tracking_grace:
                j = int(legs[np.argmax(err_now)])
                status = Status.TRACKING_ERROR
                message = (
                    f"{self._model.names[j + 2]} lags its reference by {err_now.max():.3f} rad "
                    f"for {lim.tracking_grace:.1f} s: command aborted"
                )
                aborted = True
                break
            if tc > time_out:
                status = Status.TRACKING_ERROR
                message = f"the command did not finish within {time_out:.1f} s"
                aborted = True
                break
        if aborted:
            # stop: saturated or lagging joints take their measured angle, others hold
            q_meas = self._q[7:]
            off = np.abs(self._qref - q_meas) > 0.05
            self._qref = np.where(off, q_meas, self._qref)
            np.clip(self._qref, self._ref_lo, self._ref_hi, out=self._qref)
            for _ in range(int(round(lim.settle / self.tick))):
                self._advance(self._qref, self._qref)
                k += 1
                if k % self._tele_every == 0:
                    rows.append(self._sample())
                why = self._tipping(k % self._tip_every == 0)
                if why is not None and status is not Status.TIPPED:
                    status, message = Status.TIPPED, why + f" (after: {message})"
                    self._tipped = True
                    self._tip_reason = f"{why}, at t = {self._t:.2f} s"
                    break
        elif status is Status.OK:
            bad = ctrl.finish(self)
            if bad is not None:
                status, message = bad
        if rows[-1][0] != self._t:
            rows.append(self._sample())
        self.loads.unload.clear()
        m = self.measure()
        slip = self._slide.copy()
        if status is Status.OK:
            err_end = np.abs(cmd_ref[legs] - self._q[7:][legs])
            if err_end.max() > lim.final_tracking:
                j = int(legs[np.argmax(err_end)])
                status = Status.TRACKING_ERROR
                message = (
                    f"{self._model.names[j + 2]} ended {err_end.max():.3f} rad from its "
                    f"reference (> {lim.final_tracking:.2f} rad)"
                )
        if status is Status.OK and isinstance(command, Step):
            miss = float(np.linalg.norm(m.feet[command.leg] - command.target))
            if miss > lim.foot:
                status = Status.TRACKING_ERROR
                message = (
                    f"foot {command.leg} ended {miss:.3f} m from its target "
                    f"{np.round(command.target, 3).tolist()} (> {lim.foot:.2f} m)"
                )
        if status is Status.OK and not ctrl.expect_slip and slip.max() > lim.slip:
            i = int(np.argmax(slip))
            status = Status.SLIPPED
            message = (
                f"wheel {i} slid {slip[i]:.3f} m (> {lim.slip:.2f} m) on ground with friction "
                f"{self.contacts.mu[i]:.2f}"
            )
        delta = m.base.translation - base0
        drift = delta - ctrl.expected_delta
        if isinstance(ctrl, RollController):
            drift[2] = 0.0 if ctrl.compliance else drift[2]
        drift_yaw = float(
            math.remainder(float(m.rpy[2]) - yaw0 - ctrl.expected_dyaw, 2.0 * math.pi)
        )
        if status is Status.OK:
            message = "done"
            if isinstance(command, (Roll, Rotate)):
                message = (
                    f"done; drift {np.round(drift[:2], 3).tolist()} m, "
                    f"{math.degrees(drift_yaw):+.2f} deg"
                )
        return ExecutionResult(
            status=status,
            state=self.state(),
            telemetry=self._telemetry(rows),
            duration=self._t - t_start,
            wall_time=time.perf_counter() - wall0,
            message=message,
            command=command,
            drift=drift,
            drift_yaw=drift_yaw,
            slip=slip,
            max_torque_ratio=float(ratio.max()),
            events=tuple(self._events),
        )

    # ------------------------------------------------------------------ sensing
    def observe_terrain(
        self, max_range: float | None = None, resolution: float = 0.1, legs: bool = True
    ) -> Terrain:
        """The local terrain as the chassis stereo cameras see it now (ray cast over the truth).

        See :func:`athlete_opt.sim.sensing.observe_terrain`: cells within ``max_range``
        (default ``cameras.max_range``, 10 m) in a camera's field of view and in line of sight
        (not hidden by terrain nor, with ``legs``, by the legs) get the true height plus seeded
        noise growing with distance; all others are NaN.

        Raises:
            InvalidInput: bad arguments, or no reset yet.
        """
        self._need_reset()
        m = self.measure()
        return observe_terrain(
            self.terrain,
            self.cameras,
            m.base,
            self._leg_spheres() if legs else np.zeros((0, 4)),
            self._rng_sense,
            self.gap.camera_noise,
            max_range=max_range,
            resolution=resolution,
        )

    def _leg_spheres(self) -> np.ndarray:
        """Spheres ``(n, 4)`` (x, y, z, radius) covering the leg links, for occlusion."""
        d = self._kdata
        pin.forwardKinematics(self._model, d, self._q)
        out = []
        radii = (0.12, 0.09, 0.08, 0.07, 0.25)
        for i in range(6):
            names = ("hip_pitch", "knee_pitch", "ankle_pitch", "wheel")
            pts = [d.oMi[self.robot.joint_id(f"leg{i}_{n}")].translation for n in names]
            for a, b, r in zip(pts[:-1], pts[1:], radii[1:4], strict=True):
                length = float(np.linalg.norm(b - a))
                n_s = max(2, int(length / (0.8 * r)) + 1)
                for s in np.linspace(0.0, 1.0, n_s):
                    out.append([*(a + s * (b - a)), r])
            out.append([*pts[-1], radii[4]])
        return np.array(out)

    def satellite_map(self, cell: float = 2.0) -> Terrain:
        """The coarse map the route planner uses (the same map for the same seed).

        See :func:`athlete_opt.sim.sensing.satellite_map`.

        Raises:
            InvalidInput: ``cell`` finer than the terrain or too coarse for the map.
        """
        return satellite_map(
            self.terrain,
            cell,
            np.random.default_rng(self._seed_satellite),
            self.gap.satellite_error,
        )

    def __repr__(self) -> str:
        state = f"t={self._t:.2f} s" if self._ready else "not reset"
        return (
            f"Simulator(dt={self.dt * 1e3:g} ms, seed={self.seed}, terrain={self.terrain.name!r},"
            f" {state})"
        )
