"""Fixtures for the USD reader tests: a fresh in-memory stage per test."""

import pytest
from pxr import Usd, UsdGeom


@pytest.fixture
def stage():
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    return stage
