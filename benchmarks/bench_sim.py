"""Simulator speed: real-time factor standing, stepping and rolling (dt = 1 ms, the default, and
2 ms); integration steps per second; the cost of one ``observe_terrain()`` and ``satellite_map()``;
the torque ratio after each of six 4 m rolls on the base-camp terrain (the stance must keep its
shape roll after roll).

Prints one JSON object on the last stdout line (progress on stderr). About 35 s.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

import athlete_opt as ao
from athlete_opt.commands import Roll, Step


def log(msg: str) -> None:
    print(f"[bench_sim] {msg}", file=sys.stderr, flush=True)


def main() -> dict:
    robot = ao.AthleteModel.load()
    flat = ao.Terrain.flat()
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), flat)
    sim = ao.sim.Simulator(robot, flat, seed=0)
    out: dict[str, object] = {"dt_ms": sim.dt * 1e3, "control_rate_hz": 1.0 / sim.tick}

    t0 = time.perf_counter()
    sim.reset(stance)
    out["reset_s"] = round(time.perf_counter() - t0, 3)

    res = sim.hold(5.0)
    out["standing_rtf"] = round(res.real_time_factor, 2)
    out["steps_per_s"] = round(res.duration / sim.dt / res.wall_time)
    out["us_per_step_standing"] = round(res.wall_time / (res.duration / sim.dt) * 1e6, 1)
    log(f"standing: {res.real_time_factor:.1f}x real time, {res.status.name}")

    sim.reset(stance)
    res = sim.execute(Step(0, stance.feet[0] + np.array([0.3, 0.2, 0.0])))
    out["stepping_rtf"] = round(res.real_time_factor, 2)
    out["step_duration_s"] = round(res.duration, 2)
    out["step_status"] = res.status.value
    log(f"stepping: {res.real_time_factor:.1f}x real time, {res.status.name}")

    sim.reset(stance)
    res = sim.execute(Roll(2.0, 0.0))
    out["rolling_rtf"] = round(res.real_time_factor, 2)
    out["roll_2m_duration_s"] = round(res.duration, 2)
    out["roll_2m_drift_m"] = [round(float(v), 4) for v in res.drift[:2]]
    out["roll_status"] = res.status.value
    log(f"rolling: {res.real_time_factor:.1f}x real time, {res.status.name}")

    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        obs = sim.observe_terrain()  # 20 m x 20 m window at 0.1 m
        times.append(time.perf_counter() - t0)
    out["observe_terrain_s"] = round(float(np.median(times)), 4)
    out["observe_cells"] = int(obs.elevation.size)
    out["observe_known_fraction"] = round(obs.known_fraction, 3)
    log(f"observe_terrain: {np.median(times) * 1e3:.0f} ms for {obs.shape}")

    fast = ao.sim.Simulator(robot, flat, seed=0, dt=2e-3)
    fast.reset(stance)
    out["dt2ms_standing_rtf"] = round(fast.hold(5.0).real_time_factor, 2)
    fast.reset(stance)
    out["dt2ms_stepping_rtf"] = round(
        fast.execute(Step(0, stance.feet[0] + np.array([0.3, 0.2, 0.0]))).real_time_factor, 2
    )
    fast.reset(stance)
    out["dt2ms_rolling_rtf"] = round(fast.execute(Roll(2.0, 0.0)).real_time_factor, 2)
    log(
        f"dt = 2 ms: {out['dt2ms_standing_rtf']}x / {out['dt2ms_stepping_rtf']}x / "
        f"{out['dt2ms_rolling_rtf']}x"
    )

    # a long traverse: six 4 m rolls on the base-camp terrain; the stance must keep its shape
    # (the largest torque ratio after each roll, against the planners' ~0.30)
    from athlete_opt.scenarios import base_camp

    camp = base_camp().terrain
    long = ao.sim.Simulator(robot, camp, seed=0)
    long.reset(robot.nominal_stance(ao.Pose2(4.0, 0.0, 0.0), camp))
    ratios, t0 = [], time.perf_counter()
    for _ in range(6):
        r = long.execute(Roll(4.0, 0.0))
        ratios.append(round(float(np.max(np.abs(r.state.tau[6:]) / robot.effort_limit[6:])), 3))
    out["six_rolls_end_torque_ratio"] = ratios
    out["six_rolls_wall_s"] = round(time.perf_counter() - t0, 2)
    log(f"six 4 m rolls on the base-camp terrain: end torque ratios {ratios}")

    t0 = time.perf_counter()
    sim.satellite_map(2.0)
    out["satellite_map_s"] = round(time.perf_counter() - t0, 4)
    out["target_rtf"] = 5.0
    out["meets_target"] = bool(
        min(out["standing_rtf"], out["stepping_rtf"], out["rolling_rtf"]) >= 5.0  # type: ignore[arg-type]
    )
    return out


if __name__ == "__main__":
    print(json.dumps(main()))
