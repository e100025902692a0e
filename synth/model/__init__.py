"""The model layer: module fragments, libraries, compositions, URDF assembly, tasks and value types.

Imports nothing of synth but ``synth.exceptions``.
"""
