"""Coal on cylinders: distance error against closed forms, and the cost of a call.

1. Sphere-cylinder (obstacle pairs): Coal against the point-to-solid-cylinder closed form.
2. Cylinder-cylinder (self pairs, GJK): the gap between Coal's distance and the
   separating-axis lower bound along Coal's own witness direction; the true distance lies in
   between, so the gap bounds Coal's overestimate (the model's SELF_MARGIN must exceed it).
3. Cost: ``coal.distance`` per call from Python, capsule against cylinder shapes (request
   and result reused), ``pin.computeDistances`` per configuration on the self pairs of a
   6-DOF composition of the paper's task, as cylinders and as their enclosing capsules, and
   the model's ``clearances`` (which screens self pairs with the capsules).

    python scripts/bench_collision.py [--pairs 20000]
"""

from __future__ import annotations

import argparse
import time

import coal
import numpy as np
import pinocchio as pin

from synth.model.composition import parse_composition
from synth.model.library import load_library
from synth.model.task import Task
from synth.physics.collision import REFINE, SELF_MARGIN
from synth.physics.distances import point_cylinder, separation_bound
from synth.physics.problem import Problem
from synth.physics.robot import Robot


def _pose(rng: np.random.Generator) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    T[:3, 3] = rng.uniform(-0.5, 0.5, 3)
    return T


def _transform(T: np.ndarray) -> coal.Transform3s:
    return coal.Transform3s(T[:3, :3], T[:3, 3])


def sphere_cylinder_error(pairs: int, rng: np.random.Generator) -> None:
    request = coal.DistanceRequest()
    separated: list[float] = []
    penetrating: list[float] = []
    for _ in range(pairs):
        r, length, R = rng.uniform(0.05, 0.2), rng.uniform(0.1, 1.0), rng.uniform(0.05, 0.5)
        T, S = _pose(rng), np.eye(4)
        S[:3, 3] = rng.uniform(-1.2, 1.2, 3)
        d = coal.distance(
            coal.Cylinder(r, length),
            _transform(T),
            coal.Sphere(R),
            _transform(S),
            request,
            coal.DistanceResult(),
        )
        exact = point_cylinder(S[None, :3, 3], T[None], r, length)[0] - R
        (separated if exact > 0 else penetrating).append(d - exact)
    s, p = np.array(separated), np.array(penetrating)
    print(f"sphere-cylinder, {len(s)} separated: |Coal - closed form| <= {np.abs(s).max():.1e} m")
    print(
        f"sphere-cylinder, {len(p)} penetrating: Coal - closed form in "
        f"[{p.min():.2e}, {p.max():.1e}] m (Coal's depth is never smaller)"
    )


def cylinder_cylinder_gap(pairs: int, rng: np.random.Generator) -> None:
    request = coal.DistanceRequest()
    gaps = []
    for k in range(pairs):
        a = (rng.uniform(0.05, 0.15), rng.uniform(0.1, 0.8))
        b = (rng.uniform(0.05, 0.15), rng.uniform(0.1, 0.8))
        T_a, T_b = _pose(rng), _pose(rng)
        if k % 5 == 0:  # perpendicular axes, as at the modules' connectors
            T_b[:3, :3] = T_a[:3, :3] @ np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])
        result = coal.DistanceResult()
        d = coal.distance(
            coal.Cylinder(*a), _transform(T_a), coal.Cylinder(*b), _transform(T_b), request, result
        )
        if d <= 1e-9:
            continue
        w = result.getNearestPoint2() - result.getNearestPoint1()
        w /= np.linalg.norm(w)
        gaps.append(d - separation_bound(T_a[None], a, T_b[None], b, w[None])[0])
    g = np.array(gaps)
    print(
        f"cylinder-cylinder, {len(g)} separated: Coal - lower bound: median {np.median(g):.1e}, "
        f"99.9 % {np.quantile(g, 0.999):.1e}, max {g.max():.2e} m (SELF_MARGIN {SELF_MARGIN} m)"
    )


def _per_call(a, b, rng: np.random.Generator, calls: int = 20000) -> float:
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    poses = [(_transform(_pose(rng)), _transform(_pose(rng))) for _ in range(200)]
    started = time.perf_counter()
    for k in range(calls):
        T_a, T_b = poses[k % 200]
        coal.distance(a, T_a, b, T_b, request, result)
    return (time.perf_counter() - started) / calls * 1e6


def call_cost(rng: np.random.Generator) -> None:
    sphere = coal.Sphere(0.3)
    for label, a, b in (
        ("sphere-capsule", coal.Capsule(0.1, 0.75), sphere),
        ("sphere-cylinder", coal.Cylinder(0.1, 0.75), sphere),
        ("capsule-capsule", coal.Capsule(0.1, 0.75), coal.Capsule(0.1, 0.25)),
        ("cylinder-cylinder", coal.Cylinder(0.1, 0.75), coal.Cylinder(0.1, 0.25)),
    ):
        print(f"coal.distance {label}: {_per_call(a, b, rng):.2f} us a call")
    name = "B-J1-L1-J1-L1-J1-L1-J1-L3-J2-L3-EE2"
    robot = Robot.from_composition(parse_composition(name, load_library()))
    model = Problem.of(robot, Task.default()).collisions
    Q = np.array([rng.uniform(robot.lower, robot.upper) for _ in range(2000)])
    pairs = len(model._exact.collisionPairs)
    for label, geometry in (("cylinders", model._exact), ("capsules", model._own)):
        data = pin.GeometryData(geometry)
        started = time.perf_counter()
        for q in Q:
            pin.computeDistances(robot.model, robot.data, geometry, data, q)
        seconds = (time.perf_counter() - started) / len(Q)
        print(
            f"pin.computeDistances, {name}, {pairs} self pairs as {label}: "
            f"{seconds * 1e6:.0f} us a configuration"
        )
    started = time.perf_counter()
    for q in Q:
        model.clearances(q)
    seconds = (time.perf_counter() - started) / len(Q)
    print(
        f"CollisionModel.clearances (obstacle pairs, capsule screen, cylinders within "
        f"{REFINE} m): {seconds * 1e6:.0f} us a configuration"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=20000, help="random pairs per measurement")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    sphere_cylinder_error(args.pairs, rng)
    cylinder_cylinder_gap(args.pairs, rng)
    call_cost(rng)


if __name__ == "__main__":
    main()
