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

**Parts.** :class:`Simulator` (this module: construction, the measured and true state, copies,
the compiled step's binding, sensing) has one base per concept: the tick's integration
(:mod:`athlete_opt.sim.integration`), :meth:`~Simulator.reset` (:mod:`athlete_opt.sim.reset`),
the command checks and controllers (:mod:`athlete_opt.sim.execution`) and the monitored loop
with its result (:mod:`athlete_opt.sim.monitor`); the thresholds are :class:`Limits`
(:mod:`athlete_opt.sim.limits`).
"""

from __future__ import annotations

import copy
import math
import warnings

import numpy as np
import pinocchio as pin

from athlete_opt.errors import InvalidInput
from athlete_opt.robot import AthleteModel
from athlete_opt.sim.bounds import is_number
from athlete_opt.sim.contacts import ContactParams, HeightField, WheelContacts
from athlete_opt.sim.controllers import LoadDistributor
from athlete_opt.sim.execution import CommandExecution
from athlete_opt.sim.faults import Faults, RealityGap
from athlete_opt.sim.integration import TickIntegration
from athlete_opt.sim.kernel import PhysicsKernel
from athlete_opt.sim.limits import Limits
from athlete_opt.sim.monitor import ExecutionMonitor
from athlete_opt.sim.onboard import Measurement
from athlete_opt.sim.reset import StanceReset
from athlete_opt.sim.sensing import Cameras, observe_terrain, satellite_map
from athlete_opt.sim.servos import ServoGains, Servos, ServoTick
from athlete_opt.sim.state import RobotState, rpy_of
from athlete_opt.terrain import Terrain

__all__ = ["Limits", "Measurement", "NotCopyable", "Simulator"]


class NotCopyable(InvalidInput):
    """A simulator was pickled or shallow-copied: use ``copy.deepcopy`` or a new Simulator."""


_G = 9.81


class Simulator(TickIntegration, StanceReset, CommandExecution, ExecutionMonitor):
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
