"""MJCF export: a composition's URDF compiled by MuJoCo's own URDF importer.

synth does not translate URDF to MJCF itself: MuJoCo reads the composition's URDF (the one
``synth export`` writes), with four compiler settings added in URDF's ``<mujoco>`` extension
element, and writes its MJCF:

* ``fusestatic="false"``: keep every link as a body, so the ``tcp`` body and each module's
  ``in``/``out`` frames survive (MuJoCo would fuse the bodies joined by fixed joints);
* ``discardvisual="false"``: keep the visual geometry (MuJoCo drops it from URDF by default);
  visuals become geoms of group 1 that do not collide;
* ``strippath="false"`` and the library's folder as ``meshdir``, so mesh files resolve;
* ``inertiafromgeom="false"``: masses and inertias come from the URDF's inertials only
  (MuJoCo would give a link without one the mass of its geoms at density 1000, as imported
  kits have massless connector bodies with geometry).

MuJoCo refuses moving bodies without positive mass and inertia, so a model that compiles has
positive inertias. Its XML writer prints numbers with 6 significant digits: the paper library's
transforms (multiples of 90 degrees, lengths in centimetres) survive exactly, a kit with
arbitrary angles would move by about 1e-7 m; ``tests/test_mjcf.py`` measures the round trip.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from synth.exceptions import MissingExtraError, ModelError
from synth.model.assembly import assemble_urdf
from synth.model.composition import Composition

_ROBOT_OPEN = re.compile(r"<robot\b[^>]*>")


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError:
        raise MissingExtraError("MJCF export needs MuJoCo: pip install 'synth[mjcf]'") from None
    return mujoco


def urdf_for_mujoco(urdf: str, mesh_dir: Path | None = None) -> str:
    """The URDF with MuJoCo's compiler settings for export in a ``<mujoco>`` element."""
    options = 'fusestatic="false" discardvisual="false" strippath="false" inertiafromgeom="false"'
    if mesh_dir is not None:
        options += f' meshdir="{mesh_dir}"'
    match = _ROBOT_OPEN.search(urdf)
    if match is None:
        raise ModelError("the URDF has no <robot> element")
    element = f"<mujoco><compiler {options}/></mujoco>"
    return urdf[: match.end()] + element + urdf[match.end() :]


def mjcf_from_urdf(urdf: str, *, name: str = "the URDF", mesh_dir: Path | None = None) -> str:
    """MJCF text that MuJoCo compiles from a URDF.

    Raises:
        MissingExtraError: MuJoCo is not installed.
        ModelError: MuJoCo refuses the URDF (its message is kept).
    """
    mujoco = _mujoco()
    try:
        spec = mujoco.MjSpec.from_string(urdf_for_mujoco(urdf, mesh_dir))
        spec.compile()
        xml: str = spec.to_xml()
    except ValueError as e:
        raise ModelError(f"{name}: MuJoCo cannot compile the URDF: {e}") from e
    return xml


def export_mjcf(composition: Composition) -> str:
    """The MJCF of a composition (MuJoCo's compilation of
    :func:`~synth.model.assembly.assemble_urdf`)."""
    folders = {m.path.parent for m in composition.modules}
    mesh_dir = folders.pop() if len(folders) == 1 else None
    return mjcf_from_urdf(assemble_urdf(composition), name=composition.name, mesh_dir=mesh_dir)
