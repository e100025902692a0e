"""Regenerate the shipped kits modules_urdf/improv and modules_urdf/timor_primitives from
Timor's source distribution (``pip download timor-python==1.1.1 --no-deps --no-binary
timor-python -d DIR``), with the options the kits were imported with (docs/kits.md)."""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import tarfile
import tempfile
from pathlib import Path

from synth.model.library import load_library, shipped_libraries_root
from synth.model.timor import import_modules, write_kit

SAMPLES = "src/timor_sample_robots"
KITS = {
    # kit folder: (module set, import options, library.toml rules)
    "improv": (
        "IMPROV/modules.json",
        {
            "drop": ("gearRatio", "motorInertia", "limits.acceleration", "ignore_collisions"),
            "balance_inertia": True,
            "min_moving_mass": 0.001,
        },
        {"max_consecutive_links": 1, "max_modules": 6},
    ),
    "timor_primitives": (
        "geometric_primitive_modules/modules.json",
        {"cap_infinite": 1000.0, "min_moving_mass": 0.001},
        {"max_consecutive_links": 1, "max_modules": 8},
    ),
}


def _unpack(sdist: Path, into: Path) -> Path:
    """The source tree of the sdist (a .tar.gz or an unpacked folder)."""
    if sdist.is_dir():
        return sdist
    with tarfile.open(sdist) as archive:
        archive.extractall(into, filter="data")
    (root,) = [p for p in into.iterdir() if p.is_dir()]
    return root


def _origin(sdist: Path) -> str:
    if sdist.is_dir():
        return f"the unpacked `{sdist.name}`"
    digest = hashlib.sha256(sdist.read_bytes()).hexdigest()
    return f"`{sdist.name}` (sha256 `{digest}`)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("sdist", type=Path, help="timor_python-1.1.1.tar.gz or its folder")
    parser.add_argument("--out", type=Path, default=shipped_libraries_root())
    args = parser.parse_args()
    out = args.out.resolve()
    with tempfile.TemporaryDirectory() as tmp:
        root = _unpack(args.sdist.resolve(), Path(tmp))
        os.chdir(root)  # the kits' IMPORT.md name the module sets relative to the sdist
        for kit, (modules, options, rules) in KITS.items():
            folder = out / kit
            if folder.exists():
                shutil.rmtree(folder)
            source = root / SAMPLES / modules
            result = import_modules(source.relative_to(root), **options)  # type: ignore[arg-type]
            write_kit(result, folder, **rules)  # type: ignore[arg-type]
            shutil.copyfile(root / "LICENSE", folder / "LICENSE.timor")
            with open(folder / "IMPORT.md", "a", encoding="utf-8") as report:
                report.write(
                    f"## Source\n\n`{SAMPLES}/{modules}` of {_origin(args.sdist)}; "
                    "Timor's MIT licence: `LICENSE.timor`. Regenerate with "
                    "`python scripts/import_timor_kits.py SDIST`.\n"
                )
            library = load_library(folder)
            print(f"{kit}: {len(library)} modules, {len(result.dropped)} facts dropped")


if __name__ == "__main__":
    main()
