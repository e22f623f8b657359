"""Shared fixtures. ``foam``: the OpenFOAM installation for the integration tests.

Without OpenFOAM the tests that use it are skipped on a developer's machine, but fail where
FRICOLL_REQUIRE_OPENFOAM=1 or CI=true (scripts/test.sh sets the former): in CI a skip is a failure.
"""

from __future__ import annotations

import os

import pytest

from fricoll.base.errors import OpenFOAMNotFound
from fricoll.foam.environment import FoamEnvironment, find_openfoam


@pytest.fixture(scope="session")
def foam() -> FoamEnvironment:
    try:
        env = find_openfoam()
    except OpenFOAMNotFound as exc:
        if os.environ.get("FRICOLL_REQUIRE_OPENFOAM") == "1" or os.environ.get("CI") == "true":
            pytest.fail(f"OpenFOAM is required here: {exc}")
        pytest.skip(str(exc))
    env.clean_stale_work()  # work folders left by killed runs (their process is gone)
    return env
