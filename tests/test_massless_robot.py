"""A robot built without the URDF's inertial elements has the same kinematics, limits and
torques of TCP wrenches as the one with them, bit for bit (the static and path stages build
those when the task leaves out the modules' weight); the worker's context never hands it to
a stage that asks for the masses."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from synth.exceptions import ModelError
from synth.funnel.path import PathStage
from synth.funnel.stage import Candidate, Context
from synth.funnel.static import StaticStage
from synth.model.task import Task
from synth.physics.robot import Robot
from tests.utils import random_compositions

FORCE = np.array([3.0, -4.0, -50.0])
MOMENT = np.array([1.0, 2.0, -3.0])


def test_same_kinematics_limits_and_wrench_torques(library):
    rng = np.random.default_rng(5)
    for c in random_compositions(library, 30, seed=11, min_dof=1, max_dof=7):
        full, light = Robot.from_composition(c), Robot.from_composition(c, masses=False)
        assert full.masses and not light.masses
        for name in ("lower", "upper", "effort", "prismatic"):
            assert np.array_equal(getattr(full, name), getattr(light, name))
        assert full.tcp_frame == light.tcp_frame
        assert list(full.model.jointPlacements) == list(light.model.jointPlacements)
        assert [f.placement for f in full.model.frames] == [f.placement for f in light.model.frames]
        Q = rng.uniform(full.lower, full.upper, (20, full.nq))
        for moment in (np.zeros(3), MOMENT):
            for many in (Q[:3], Q):  # a loop of single calls, and the pool
                a = full.static_torques_many(many, FORCE, moment)
                assert np.array_equal(a, light.static_torques_many(many, FORCE, moment))
            q = Q[0]
            assert np.array_equal(
                full.static_torques(q, FORCE, moment), light.static_torques(q, FORCE, moment)
            )
        assert np.array_equal(full.jacobian(Q[1]), light.jacobian(Q[1]))


def test_the_modules_weight_needs_the_masses(library):
    (c,) = random_compositions(library, 1, seed=2, min_dof=3, max_dof=5)
    light = Robot.from_composition(c, masses=False)
    q = np.zeros(light.nq)
    with pytest.raises(ModelError, match="weight"):
        light.static_torques(q, FORCE, gravity=(0.0, 0.0, -9.81))
    with pytest.raises(ModelError, match="weight"):
        light.static_torques_many(q[None], FORCE, gravity=(0.0, 0.0, -9.81))


def test_context_rebuilds_a_massless_robot_when_masses_are_asked(library):
    task = Task.default()
    context = Context()
    first, second = random_compositions(library, 2, seed=7, min_dof=3, max_dof=6)
    light = context.problem(first, task, masses=False).robot
    assert not light.masses
    full = context.problem(first, task).robot
    assert full.masses and full is not light
    assert context.robot(first, masses=False) is full  # one with masses serves too
    assert context.robot(second).masses


@pytest.mark.parametrize("stage", [StaticStage, PathStage])
def test_stages_build_massless_robots_only_without_the_modules_weight(library, stage):
    task = Task.default()
    assert not task.module_gravity
    (c,) = random_compositions(library, 1, seed=4, min_dof=4, max_dof=6)
    q = np.zeros(c.dof)
    for t in (task, replace(task, module_gravity=True)):
        context = Context()
        stage().evaluate([Candidate(c, (q,), (q,))], t, context)
        assert context.robot(c, masses=False).masses is t.module_gravity
