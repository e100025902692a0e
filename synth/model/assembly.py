"""Assembly: a composition becomes one URDF robot description.

Each module's fragment gets the prefix ``m<position>_<module>_`` (``m3_J1_``), a fixed joint
``m<i>_to_m<i+1>`` attaches the ``in`` frame of module i+1 to the ``out`` frame of module i,
and a fixed joint ``tcp_joint`` adds the ``tcp`` link at the end effector's ``out`` frame.
The root link is the base's ``in`` frame, the robot's base frame.
"""

from __future__ import annotations

from synth.model.composition import Composition
from synth.model.module import ModuleSpec

TCP_LINK = "tcp"
URDF_HEADER = '<?xml version="1.0"?>\n'


def module_prefix(position: int, spec: ModuleSpec) -> str:
    """The name prefix of the module at ``position`` (0 = base) in an assembled URDF."""
    return f"m{position}_{spec.name}_"


def assemble_urdf(composition: Composition, *, shapes: bool = True, inertial: bool = True) -> str:
    """The URDF text of a composition; loads in Pinocchio, yourdfpy and other URDF consumers.
    Without ``shapes`` the links have no visual or collision elements: the same kinematic
    and inertial model, which Pinocchio parses in about 0.6 of the time. Without
    ``inertial`` (and shapes) they have no inertial elements either: the same joints, frames
    and limits (the same forward kinematics, bit for bit), parsed in about 0.6 of that."""
    modules = composition.modules
    parts = [URDF_HEADER, f'<robot name="{composition.name}">\n']
    previous_out = ""
    for position, spec in enumerate(modules):
        prefix = module_prefix(position, spec)
        if previous_out:
            parts.append(
                f'<joint name="m{position - 1}_to_m{position}" type="fixed">'
                f'<parent link="{previous_out}"/><child link="{prefix}{spec.in_link}"/></joint>\n'
            )
        parts.append(spec.urdf(prefix, shapes=shapes, inertial=inertial))
        parts.append("\n")
        previous_out = prefix + spec.out_link
    parts.append(
        f'<joint name="{TCP_LINK}_joint" type="fixed"><parent link="{previous_out}"/>'
        f'<child link="{TCP_LINK}"/></joint>\n<link name="{TCP_LINK}"/>\n</robot>\n'
    )
    return "".join(parts)
