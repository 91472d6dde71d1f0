"""Shared fixtures: the robot (loaded once) and the reference terrains."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

import athlete_opt as ao  # noqa: E402


@pytest.fixture(scope="session")
def robot() -> ao.AthleteModel:
    return ao.AthleteModel.load()


@pytest.fixture(scope="session")
def flat() -> ao.Terrain:
    return ao.Terrain.flat(size=(20.0, 20.0), resolution=0.05)


@pytest.fixture(scope="session")
def ledge() -> ao.Terrain:
    return ao.Terrain.ledge(height=0.5, distance=3.0)


@pytest.fixture(scope="session")
def nominal(robot, flat) -> ao.Stance:
    return robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), flat)
