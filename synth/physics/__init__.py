"""The physics layer: the Robot (Pinocchio), kinematics, IK, torques, the collision model (Coal),
certification and joint paths. Imports ``synth.model``.
"""
