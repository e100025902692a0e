"""Module libraries: a folder of module files, loaded and validated as a whole."""

from __future__ import annotations

import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from synth.exceptions import LibraryError
from synth.model.module import KINDS, Kind, ModuleSpec, parse_module, sort_modules
from synth.model.urdf_rules import MAX_MODULE_FILES

DEFAULT_LIBRARY = "paper"
"""The shipped library: the seed paper's Table I modules."""
SETTINGS = "library.toml"
"""Optional file of a library folder: ``currency = "EUR"``, the unit of the modules' prices."""


def shipped_libraries_root() -> Path:
    """The folder that holds the shipped libraries (``modules_urdf/``).

    An installed wheel carries it inside the package (``synth/modules_urdf``); a source
    checkout has it beside the package.
    """
    package = Path(__file__).resolve().parents[1]
    for candidate in (package / "modules_urdf", package.parent / "modules_urdf"):
        if (candidate / DEFAULT_LIBRARY).is_dir():
            return candidate
    raise LibraryError(
        f"the shipped module libraries are missing (looked in {package / 'modules_urdf'} "
        f"and {package.parent / 'modules_urdf'}); reinstall synth"
    )


@dataclass(frozen=True)
class ModuleLibrary:
    """A validated set of modules, in library order (kind, then natural name order).

    Attributes:
        name: The library's name (its folder's name).
        path: The folder it was loaded from.
        modules: Module name -> spec, in library order.
        currency: The unit of the modules' prices (``library.toml``), empty when not given.
    """

    name: str
    path: Path
    modules: Mapping[str, ModuleSpec] = field(repr=False)
    currency: str = ""

    def __post_init__(self) -> None:
        ordered = {m.name: m for m in sort_modules(self.modules.values())}
        object.__setattr__(self, "modules", MappingProxyType(ordered))
        missing = [k for k in KINDS if not self.of_kind(k)]
        if missing:
            raise LibraryError(
                f"{self.path}: the library has no {' and no '.join(missing)} module; "
                "a composition needs a base, a joint, a link and an end effector"
            )

    @classmethod
    def load(cls, path: Path | str | None = None) -> ModuleLibrary:
        """Load every ``*.xml`` module file of a folder (the shipped library when None).

        Raises:
            LibraryError: The folder is missing or empty, two files define the same module,
                or a kind is missing.
            ModuleError: A module file is invalid (the first one found, in file name order).
        """
        folder = shipped_libraries_root() / DEFAULT_LIBRARY if path is None else Path(path)
        if not folder.is_dir():
            raise LibraryError(
                f"{folder}: not a folder; --library takes a folder of module files (*.xml)"
            )
        files = module_files(folder)
        modules: dict[str, ModuleSpec] = {}
        for file in files:
            spec = parse_module(file)
            if spec.name in modules:
                raise LibraryError(
                    f"{file}: module name {spec.name!r} is already defined by "
                    f"{modules[spec.name].path}; module names must be unique"
                )
            modules[spec.name] = spec
        currency = _currency(folder / SETTINGS)
        return cls(name=folder.resolve().name, path=folder, modules=modules, currency=currency)

    def __getitem__(self, name: str) -> ModuleSpec:
        try:
            return self.modules[name]
        except KeyError:
            raise LibraryError(
                f"unknown module {name!r}; library {self.name!r} has {', '.join(self.modules)}"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self.modules

    def __iter__(self) -> Iterator[ModuleSpec]:
        return iter(self.modules.values())

    def __len__(self) -> int:
        return len(self.modules)

    def of_kind(self, kind: Kind) -> tuple[ModuleSpec, ...]:
        """The modules of one kind, in library order."""
        return tuple(m for m in self.modules.values() if m.kind == kind)

    @property
    def bases(self) -> tuple[ModuleSpec, ...]:
        return self.of_kind("base")

    @property
    def joints(self) -> tuple[ModuleSpec, ...]:
        return self.of_kind("joint")

    @property
    def links(self) -> tuple[ModuleSpec, ...]:
        return self.of_kind("link")

    @property
    def end_effectors(self) -> tuple[ModuleSpec, ...]:
        return self.of_kind("end_effector")


def module_files(folder: Path) -> list[Path]:
    """The module files of a folder: ``*.xml``, not hidden, in name order.

    Hidden files (``.J9.xml``, editor backups) are skipped; a file ending in ``.XML`` or
    another case is refused rather than silently skipped.

    Raises:
        LibraryError: A wrongly cased suffix, too many files, or none.
    """
    files = []
    for entry in sorted(folder.iterdir()):
        name = entry.name
        if name.startswith(".") or not name.lower().endswith(".xml"):
            continue
        if not name.endswith(".xml"):
            raise LibraryError(
                f"{entry}: module files end in '.xml' (lower case); rename it or move it away"
            )
        files.append(entry)
        if len(files) > MAX_MODULE_FILES:
            raise LibraryError(f"{folder}: more than {MAX_MODULE_FILES} module files")
    if not files:
        raise LibraryError(f"{folder}: holds no module files (*.xml)")
    return files


def _currency(path: Path) -> str:
    """The ``currency`` of a library's ``library.toml`` ("" when there is no such file)."""
    if not path.exists():
        return ""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise LibraryError(f"{path}: cannot read it as TOML ({e})") from e
    for key in data:
        if key != "currency":
            raise LibraryError(f"{path}: {key}: unknown key; valid keys: currency")
    currency = data.get("currency", "")
    if not isinstance(currency, str):
        raise LibraryError(f'{path}: currency: must be a string such as "EUR", got {currency!r}')
    return currency


def load_library(path: Path | str | None = None) -> ModuleLibrary:
    """Load a module library folder; the shipped ``paper`` library when ``path`` is None."""
    return ModuleLibrary.load(path)
