"""Benchmark URDF assembly and Pinocchio model building over every composition of the paper.

Prints, over all 18660 compositions of the shipped library (2 to 6 DOF): the median URDF
assembly time and Pinocchio build time per composition, compositions per second, the core
count, and, as baselines run in this process, yourdfpy parsing the same URDFs (on a sample)
and the ratio of the two.
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
import time

import pinocchio as pin
import yourdfpy

from synth.model.assembly import assemble_urdf
from synth.model.composition import Enumeration
from synth.model.library import load_library
from synth.physics.robot import Robot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sample", type=int, default=500, help="compositions for yourdfpy")
    args = parser.parse_args()
    enumeration = Enumeration(load_library(), 2, 6)
    assembly, build, robot_build = [], [], []
    started = time.perf_counter()
    for composition in enumeration:
        t0 = time.perf_counter()
        urdf = assemble_urdf(composition)
        t1 = time.perf_counter()
        pin.buildModelFromXML(urdf)
        t2 = time.perf_counter()
        assembly.append(t1 - t0)
        build.append(t2 - t1)
    total = time.perf_counter() - started
    step = max(1, len(enumeration) // args.sample)
    parse = []
    sample = [enumeration.at(k) for k in range(1, len(enumeration) + 1, step)]
    for composition in sample:
        urdf = assemble_urdf(composition)
        t0 = time.perf_counter()
        Robot(urdf, composition)
        robot_build.append(time.perf_counter() - t0)
    for composition in sample:
        urdf = assemble_urdf(composition)
        t0 = time.perf_counter()
        yourdfpy.URDF.load(io.StringIO(urdf), load_meshes=False)
        parse.append(time.perf_counter() - t0)
    us = 1e6
    print(f"compositions: {len(enumeration)}; cores: {os.cpu_count()}; one process")
    print(f"URDF assembly, median:            {statistics.median(assembly) * us:8.1f} us")
    print(f"Pinocchio buildModelFromXML, median: {statistics.median(build) * us:8.1f} us")
    print(
        f"synth Robot (model + data + bodies), median ({len(parse)}): "
        f"{statistics.median(robot_build) * us:8.1f} us"
    )
    print(
        f"assembly + model, all compositions: {total:.2f} s = "
        f"{len(enumeration) / total:.0f} compositions/s"
    )
    print(
        f"baseline, yourdfpy.URDF.load of the same URDFs, median ({len(parse)}): "
        f"{statistics.median(parse) * us:8.1f} us "
        f"({statistics.median(parse) / statistics.median(build):.1f}x Pinocchio's build)"
    )


if __name__ == "__main__":
    main()
