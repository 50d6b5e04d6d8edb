"""Shared fixtures of the robot tests: the Table 1 muscle's force table and resampled curves."""

import pytest

from hpam_core import preset


@pytest.fixture(scope="session")
def design():
    return preset("table1-a60")


@pytest.fixture(scope="session")
def table(design):
    from hpam_core.table import get_table

    return get_table(design)  # on-disk cache; built once (~30 s) if missing


@pytest.fixture(scope="session")
def curves(table):
    from hpam_robot.actuation.bank import MuscleCurves

    return MuscleCurves(table)


@pytest.fixture(scope="session")
def worm_curves(table):
    from hpam_robot.robots.worm import WormConfig, worm_curves

    return worm_curves(table, WormConfig())


@pytest.fixture(scope="session")
def arm_curves(table):
    from hpam_robot.robots.arm import arm_curves

    return arm_curves(table)
