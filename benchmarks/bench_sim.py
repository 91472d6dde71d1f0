"""Simulator speed against MuJoCo, in one run: steps per second standing, rolling and stepping.

The reference is MuJoCo (``ao.sim.mujoco_model``: the same URDF, the same ``dt`` = 1 ms, PD
position servos with the simulator's gains and effort limits, a floor; the ``implicitfast``
integrator) stepped from a Python loop of ``mujoco.mj_step``, the way a user would drive it.
Each scene runs the project's simulator and MuJoCo for the same simulated time, alternately,
three times each (both see the same machine load; each side's best run counts, the least
disturbed by other processes); the figure that matters is ``ratio_*`` = project steps/s /
MuJoCo steps/s (wall clock), with ``ratio_*_cpu`` the same per CPU second of the process (steadier
on a shared machine), and ``ratio_physics_loop_cpu`` the integration loop alone (contacts,
servos, ABA; no controllers) against MuJoCo; ``compiled_step`` says whether the loop ran the
contact and servo laws as one compiled graph (``athlete_opt.sim.kernel``; False: the laws on
Python floats, about half the loop's speed).

* standing: ``Simulator.hold(2.0)`` / MuJoCo holding the stance's joint angles;
* rolling: ``execute(Roll(2.0, 0.0))`` (steer, roll, settle) / MuJoCo with the six wheel servo
  targets turning at 1 rad/s (0.25 m/s of rim) for as long;
* stepping: ``execute(Step(...))`` (weight shift, lift, swing, touch-down, load) / MuJoCo
  lifting leg 0's foot 0.3 m and putting it back down by its servo targets, for as long.

The project's figures include its onboard controllers (100 Hz), weight distribution (50 Hz),
execution monitor and telemetry; MuJoCo's only the physics. Also: the cost of one
``observe_terrain()`` and ``satellite_map()``, the real-time factors at ``dt`` = 2 ms, and the
torque ratio after each of six 4 m rolls on the base-camp terrain (the stance keeps its shape).

Prints one JSON object on the last stdout line (progress on stderr). About a minute.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

import athlete_opt as ao
from athlete_opt.commands import Roll, Step

_REPEATS = 3


def log(msg: str) -> None:
    print(f"[bench_sim] {msg}", file=sys.stderr, flush=True)


def _mujoco_rate(
    robot: ao.AthleteModel, stance: ao.Stance, scene: str, seconds: float
) -> tuple[float, float]:
    """MuJoCo steps per wall and per CPU second over ``seconds`` of simulated ``scene``."""
    import mujoco

    from athlete_opt.sim.mujoco_model import joint_map, to_mujoco_state

    model = ao.sim.mujoco_model(robot, dt=1e-3)
    data = mujoco.MjData(model)
    qpos, _ = to_mujoco_state(joint_map(robot, model), stance.q)
    data.qpos[:] = qpos
    ref = stance.q[7:].copy()
    data.ctrl[:] = ref
    for _ in range(200):
        mujoco.mj_step(model, data)
    n = int(round(seconds / model.opt.timestep))
    dt = model.opt.timestep
    wheels = np.array([robot.wheel_v_index(i) - 6 for i in range(6)])
    cols = robot.v_indices(0) - 6
    if scene == "stepping":
        up = stance.feet[0] + np.array([0.0, 0.0, 0.3])
        q_up, _, ok = robot.leg_ik_batch(0, stance.chassis, up[None])
        lift = q_up[0] - ref[cols] if ok[0] else np.zeros(6)
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(n):
        if scene == "rolling":
            data.ctrl[wheels] = ref[wheels] + 1.0 * k * dt
        elif scene == "stepping":
            s = min(1.0, 2.0 * k / n) if k < n / 2 else max(0.0, 2.0 - 2.0 * k / n)
            data.ctrl[cols] = ref[cols] + s * lift
        mujoco.mj_step(model, data)
    return n / (time.perf_counter() - t0), n / (time.process_time() - c0)


def _versus_mujoco(robot: ao.AthleteModel, flat: ao.Terrain, stance: ao.Stance) -> dict:
    out: dict[str, object] = {}
    scenes = {
        "standing": None,
        "rolling": Roll(2.0, 0.0),
        "stepping": Step(0, stance.feet[0] + np.array([0.3, 0.2, 0.0])),
    }
    sim = ao.sim.Simulator(robot, flat, seed=0, dt=1e-3)
    for name, cmd in scenes.items():
        ours, refs, ours_cpu, refs_cpu = [], [], [], []
        for _ in range(_REPEATS):  # alternately, so both see the same machine load
            sim.reset(stance)
            c0 = time.process_time()
            res = sim.hold(2.0) if cmd is None else sim.execute(cmd)
            steps = res.duration / sim.dt
            ours_cpu.append(steps / (time.process_time() - c0))
            ours.append(steps / res.wall_time)
            wall, cpu = _mujoco_rate(robot, stance, name, res.duration)
            refs.append(wall)
            refs_cpu.append(cpu)
        best, ref = max(ours), max(refs)  # best of the runs: the least disturbed
        out[f"{name}_steps_per_s"] = round(best)
        out[f"{name}_mujoco_steps_per_s"] = round(ref)
        out[f"ratio_{name}"] = round(best / ref, 3)
        out[f"ratio_{name}_cpu"] = round(max(ours_cpu) / max(refs_cpu), 3)
        out[f"{name}_rtf"] = round(best * sim.dt, 2)
        out[f"{name}_status"] = res.status.value
        log(
            f"{name}: {best:.0f} steps/s vs MuJoCo {ref:.0f} (runs {np.round(ours).tolist()} / "
            f"{np.round(refs).tolist()}): ratio {best / ref:.2f} (per CPU second "
            f"{out[f'ratio_{name}_cpu']:.2f}), {best * sim.dt:.1f}x real time, {res.status.name}"
        )
    # the physics loop alone (one control tick of 10 steps, references held), per CPU second
    sim.reset(stance)
    qa = sim.q_ref
    c0 = time.process_time()
    for _ in range(100):
        sim._advance(qa, qa)
    loop = 100 * sim._substeps / (time.process_time() - c0)
    _, ref_cpu = _mujoco_rate(robot, stance, "standing", 1.0)
    out["compiled_step"] = sim._kernel is not None  # the contact + servo laws as one graph
    out["physics_loop_steps_per_cpu_s"] = round(loop)
    out["ratio_physics_loop_cpu"] = round(loop / ref_cpu, 3)
    log(f"physics loop alone: {loop:.0f} steps per CPU s, {loop / ref_cpu:.2f} of MuJoCo's")
    return out


def main() -> dict:
    robot = ao.AthleteModel.load()
    flat = ao.Terrain.flat()
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), flat)
    sim = ao.sim.Simulator(robot, flat, seed=0)
    out: dict[str, object] = {"dt_ms": sim.dt * 1e3, "control_rate_hz": 1.0 / sim.tick}

    t0 = time.perf_counter()
    sim.reset(stance)
    out["reset_s"] = round(time.perf_counter() - t0, 3)
    out.update(_versus_mujoco(robot, flat, stance))
    ratios = [out[f"ratio_{s}"] for s in ("standing", "rolling", "stepping")]
    out["ratio_min"] = min(ratios)  # type: ignore[type-var]
    out["target_ratio"] = 0.5
    out["meets_target"] = bool(out["ratio_min"] >= 0.5)  # type: ignore[operator]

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
    out["dt2ms_standing_rtf"] = round(fast.hold(2.0).real_time_factor, 2)
    fast.reset(stance)
    out["dt2ms_rolling_rtf"] = round(fast.execute(Roll(2.0, 0.0)).real_time_factor, 2)
    log(f"dt = 2 ms: {out['dt2ms_standing_rtf']}x / {out['dt2ms_rolling_rtf']}x real time")

    # a long traverse: six 4 m rolls on the base-camp terrain; the stance must keep its shape
    # (the largest torque ratio after each roll, against the planners' ~0.30)
    from athlete_opt.scenarios import base_camp

    camp = base_camp().terrain
    long = ao.sim.Simulator(robot, camp, seed=0)
    long.reset(robot.nominal_stance(ao.Pose2(4.0, 0.0, 0.0), camp))
    end_ratios, t0 = [], time.perf_counter()
    for _ in range(6):
        r = long.execute(Roll(4.0, 0.0))
        end_ratios.append(round(float(np.max(np.abs(r.state.tau[6:]) / robot.effort_limit[6:])), 3))
    out["six_rolls_end_torque_ratio"] = end_ratios
    out["six_rolls_wall_s"] = round(time.perf_counter() - t0, 2)
    log(f"six 4 m rolls on the base-camp terrain: end torque ratios {end_ratios}")

    t0 = time.perf_counter()
    sim.satellite_map(2.0)
    out["satellite_map_s"] = round(time.perf_counter() - t0, 4)
    return out


if __name__ == "__main__":
    print(json.dumps(main()))
