"""The damped pendulum of tests/nonlinear (a small model for the ARSO study's frame)."""

from __future__ import annotations

import pytest

from tests.nonlinear.conftest import PENDULUM


@pytest.fixture(scope="session")
def pendulum():
    from sdpkit.nonlinear import model_from_toml

    return model_from_toml(PENDULUM, file="pendulum.toml")
