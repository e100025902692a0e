"""Planners of the obstacles stage's cascade beyond the paper's own (``synth.planner``)."""
