"""The reality gap: what makes the simulated robot differ from the plan, seeded and configurable.

Two dataclasses configure it:

* :class:`RealityGap` -- physical imperfections that act *continuously*: the per-wheel rolling
  radius error (odometry drift when rolling), the steering misalignment of each wheel (lateral
  drift), the friction coefficient of ``slippery`` terrain cells, the stereo noise of the
  cameras and the error of the satellite map. Joint sag is not here: it comes from the finite
  servo stiffness (``ServoGains``: a joint under torque ``tau`` settles ``tau / kp`` short of its
  reference).
* :class:`Faults` -- discrete faults of the robot's electronics: force-sensor drift that grows
  with every command and makes the motors *refuse* commands (``Status.REFUSED``) until a
  ``Recalibrate``, a deterministic refusal for tests (:meth:`Faults.inject_refusal`), and random
  command failures (``Status.FAILED``) with a given probability.

Every random draw uses ``numpy`` Generators derived from the simulator's seed, so a run is
reproducible: the same seed, terrain and command sequence give the same result, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from athlete_opt.errors import InvalidInput

__all__ = ["Faults", "RealityGap"]


def _check(owner: str, name: str, value: object, *, lo: float = 0.0, hi: float = math.inf) -> float:
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    if not ok or not math.isfinite(float(value)) or not lo <= float(value) <= hi:  # type: ignore[arg-type]
        raise InvalidInput(
            f"{owner}.{name} must be a finite number in [{lo:g}, {hi:g}], got {value!r}"
        )
    return float(value)  # type: ignore[arg-type]


@dataclass(frozen=True)
class RealityGap:
    """Continuous imperfections of the simulated robot and its sensors.

    Attributes:
        wheel_radius_error: standard deviation of each wheel's true rolling radius relative to
            the model's ``r_w`` [-] (0.004 = 0.4 %: 1 mm on a 0.25 m wheel). The controller
            spins the wheels for the nominal radius, so a roll of ``d`` metres travels
            ``d (1 + e_i)`` on wheel ``i``: the chassis ends short or long and turns a little.
        steering_error: standard deviation of each wheel's constant steering misalignment
            [rad]: a lateral drift of about ``d * mean(error)`` over a roll of ``d`` metres.
        slippery_friction: Coulomb coefficient [-] used on cells flagged ``slippery`` (the
            terrain's own friction layer is used elsewhere).
        camera_noise: stereo height noise ``sigma(d) = a + b d^2`` [m] at distance ``d`` [m],
            as ``(a, b)`` (stereo depth error grows with the square of the range).
        satellite_error: standard deviation [m] of the smooth error field of the satellite map
            (plus a global bias of a third of it).
    """

    wheel_radius_error: float = 0.004
    steering_error: float = 0.004
    slippery_friction: float = 0.1
    camera_noise: tuple[float, float] = (0.005, 0.0005)
    satellite_error: float = 0.15

    def __post_init__(self) -> None:
        _check("RealityGap", "wheel_radius_error", self.wheel_radius_error, hi=0.2)
        _check("RealityGap", "steering_error", self.steering_error, hi=0.3)
        _check("RealityGap", "slippery_friction", self.slippery_friction, hi=2.0)
        _check("RealityGap", "satellite_error", self.satellite_error, hi=10.0)
        try:
            a, b = (float(x) for x in self.camera_noise)
        except (TypeError, ValueError):
            raise InvalidInput(
                "RealityGap.camera_noise must be a pair (a [m], b [1/m]), got "
                f"{self.camera_noise!r}"
            ) from None
        _check("RealityGap", "camera_noise[0]", a, hi=1.0)
        _check("RealityGap", "camera_noise[1]", b, hi=1.0)
        object.__setattr__(self, "camera_noise", (a, b))

    @classmethod
    def none(cls) -> RealityGap:
        """A perfect robot: exact wheels, exact steering, noiseless sensors.

        Slippery cells keep their low friction: that is the terrain, not the robot.
        """
        return cls(0.0, 0.0, 0.1, (0.0, 0.0), 0.0)


@dataclass
class Faults:
    """Force-sensor drift, refusals and random command failures (config + run-time state).

    Each executed command (anything but ``Recalibrate``) adds to the bias of every leg's force
    sensor a random increment ``sensor_drift_rate * U(0.5, 1.5)`` [N], with a sign fixed per leg
    (seeded). Before a command runs, the motors check the sensors: if any leg's bias exceeds
    ``refuse_threshold`` [N], the command is refused (``Status.REFUSED``, no motion) -- until a
    ``Recalibrate`` of that leg (lift it, re-zero the sensor, put it down) clears the bias.
    With the defaults (8 N per command, threshold 250 N) a refusal comes after about 30
    commands. The simulator reports the sensed forces (true + bias) in ``RobotState``.

    With ``failure_probability`` p, each command fails with probability p (seeded): it starts,
    runs a random fraction (10-90 %) of its nominal duration and stops where it is
    (``Status.FAILED``).

    The simulator keeps a reference to this object (``sim.faults``): calling
    :meth:`inject_refusal` on it, before or after building the simulator, takes effect.

    Attributes:
        sensor_drift_rate: mean bias increment per command [N], >= 0.
        refuse_threshold: bias beyond which commands are refused [N], > 0.
        failure_probability: probability that a command fails [-], in [0, 1].
        bias: current force-sensor bias per leg ``(6,)`` [N] (run-time state).
        commands: number of commands executed since the last reset (run-time state).
    """

    sensor_drift_rate: float = 8.0
    refuse_threshold: float = 250.0
    failure_probability: float = 0.0
    bias: np.ndarray = field(default_factory=lambda: np.zeros(6), repr=False)
    commands: int = field(default=0, init=False, repr=False)
    _refuse_after: int | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self.sensor_drift_rate = _check("Faults", "sensor_drift_rate", self.sensor_drift_rate)
        self.refuse_threshold = _check("Faults", "refuse_threshold", self.refuse_threshold)
        if self.refuse_threshold <= 0.0:
            raise InvalidInput("Faults.refuse_threshold must be > 0 [N]")
        self.failure_probability = _check(
            "Faults", "failure_probability", self.failure_probability, hi=1.0
        )
        self.bias = np.zeros(6) if self.bias is None else np.array(self.bias, dtype=float)
        if self.bias.shape != (6,):
            raise InvalidInput(f"Faults.bias must have shape (6,), got {self.bias.shape}")

    @classmethod
    def none(cls) -> Faults:
        """No sensor drift, no refusals, no random failures."""
        return cls(sensor_drift_rate=0.0, refuse_threshold=1e9, failure_probability=0.0)

    # ------------------------------------------------------------------ run-time
    def inject_refusal(self, after_n_commands: int = 0) -> None:
        """Trip one leg's force sensor past the threshold after ``after_n_commands`` commands.

        The next command after those ``after_n_commands`` executed ones is refused.

        ``inject_refusal(0)``: the very next command is refused.

        Raises:
            InvalidInput: ``after_n_commands`` is not an integer >= 0.
        """
        if (
            isinstance(after_n_commands, bool)
            or not isinstance(after_n_commands, (int, np.integer))
            or after_n_commands < 0
        ):
            raise InvalidInput(
                f"after_n_commands must be an integer >= 0, got {after_n_commands!r}"
            )
        self._refuse_after = int(after_n_commands)
        if self._refuse_after == 0:
            self._trip()

    def _trip(self) -> None:
        leg = int(np.argmax(np.abs(self.bias)))
        self.bias[leg] = 1.5 * self.refuse_threshold * (1.0 if self.bias[leg] >= 0 else -1.0)
        self._refuse_after = None

    @property
    def refusing(self) -> bool:
        """True while some leg's sensor bias exceeds :attr:`refuse_threshold`."""
        return bool(np.max(np.abs(self.bias)) > self.refuse_threshold)

    @property
    def drifted_legs(self) -> tuple[int, ...]:
        """Legs whose sensor bias exceeds the threshold."""
        return tuple(int(i) for i in np.flatnonzero(np.abs(self.bias) > self.refuse_threshold))

    def _reset(self) -> None:
        self.bias = np.zeros(6)
        self.commands = 0

    def _after_command(self, rng: np.random.Generator, signs: np.ndarray) -> None:
        """Grow the drift after an executed command (called by the simulator)."""
        self.commands += 1
        if self.sensor_drift_rate > 0.0:
            self.bias = self.bias + signs * self.sensor_drift_rate * rng.uniform(0.5, 1.5, 6)
        if self._refuse_after is not None:
            self._refuse_after -= 1
            if self._refuse_after <= 0:
                self._trip()

    def _recalibrated(self, legs: tuple[int, ...]) -> None:
        for leg in legs:
            self.bias[leg] = 0.0
