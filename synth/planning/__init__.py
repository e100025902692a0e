"""The planning layer: the paper's avoidance planner, the TS-RRT baseline and OMPL's planners.

Imports ``synth.physics`` and ``synth.model``.
"""
