"""Robot model figures: IK per call (scalar and batched), reach polygon, nominal stance."""

from __future__ import annotations

import json
import time

import numpy as np

import athlete_opt as ao
from athlete_opt.geometry import se3_from_pose2


def _per_call(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def main() -> dict:
    robot = ao.AthleteModel.load()
    flat = ao.Terrain.flat()
    chassis = se3_from_pose2(ao.Pose2(0.0, 0.0, 0.0), 1.3)
    target = np.array([2.6, 0.1, 0.05])
    pts = np.column_stack([np.random.default_rng(0).uniform(1.8, 3.2, (1000, 2)), np.zeros(1000)])
    stance = robot.nominal_stance(ao.Pose2(0, 0, 0), flat)
    out = {
        "mass_kg": robot.mass,
        "nq": robot.model.nq,
        "nv": robot.model.nv,
        "nominal_hip_height_m": stance.height,
        "nominal_com_height_m": float(stance.com[2]),
        "leg_ik_us": 1e6 * _per_call(lambda: robot.leg_ik(0, chassis, target), 3000),
        "leg_ik_batch_1000_ms": 1e3 * _per_call(lambda: robot.leg_ik_batch(0, chassis, pts), 30),
        "reach_polygon_ms": 1e3 * _per_call(lambda: robot.reach_polygon(0, chassis, 0.0), 50),
        "nominal_stance_ms": 1e3
        * _per_call(lambda: robot.nominal_stance(ao.Pose2(0, 0, 0), flat), 100),
    }
    try:
        out["nominal_support_margin_m"] = float(ao.stability.support_margin(stance))
    except (ImportError, AttributeError):
        pass
    return {k: round(v, 4) if isinstance(v, float) else v for k, v in out.items()}


if __name__ == "__main__":
    print(json.dumps(main()))
