"""Module libraries: a folder of module files, loaded and validated as a whole."""

from __future__ import annotations

import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from synth.exceptions import CompositionError, LibraryError
from synth.model.connectors import ChainRules
from synth.model.module import KINDS, Kind, ModuleSpec, parse_module, sort_modules
from synth.model.urdf_rules import MAX_MODULE_FILES

DEFAULT_LIBRARY = "paper"
"""The shipped library: the seed paper's Table I modules."""
SETTINGS = "library.toml"
"""Optional file of a library folder: ``currency = "EUR"``, the unit of the modules' prices,
and a ``[composition]`` table of chain rules (:data:`RULE_KEYS`)."""
RULE_KEYS = {
    "max_modules": "the most modules in a composition, base and end effector included",
    "max_consecutive_links": "the most link modules in a row",
    "min_joint_modules": "the fewest joint modules in a composition (default 1)",
    "before_end_effector": "modules allowed only directly before the end effector",
}
"""The keys of ``library.toml``'s ``[composition]`` table (the DOF range comes from the task)."""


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
        rules: The chain rules of ``library.toml``'s ``[composition]`` table (its DOF range
            is replaced by the task's).
    """

    name: str
    path: Path
    modules: Mapping[str, ModuleSpec] = field(repr=False)
    currency: str = ""
    rules: ChainRules = field(default_factory=ChainRules)

    def __post_init__(self) -> None:
        ordered = {m.name: m for m in sort_modules(self.modules.values())}
        object.__setattr__(self, "modules", MappingProxyType(ordered))
        needed: tuple[Kind, ...] = KINDS if self.paper_grammar else ("base", "end_effector")
        missing = [k for k in needed if not self.of_kind(k)]
        if missing:
            what = (
                "a base, a joint, a link and an end effector"
                if self.paper_grammar
                else "a base and an end effector"
            )
            raise LibraryError(
                f"{self.path}: the library has no {' and no '.join(missing)} module; "
                f"a composition needs {what}"
            )
        unknown = sorted(self.rules.before_end_effector - set(ordered))
        if unknown:
            raise LibraryError(
                f"{self.path / SETTINGS}: composition.before_end_effector: unknown module "
                f"{unknown[0]!r}; library modules: {', '.join(ordered)}"
            )

    @property
    def paper_grammar(self) -> bool:
        """True when no module declares connectors (the paper's implicit ones)."""
        return not any(m.declares_connectors for m in self.modules.values())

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
        currency, rules = _settings(folder / SETTINGS)
        return cls(
            name=folder.resolve().name, path=folder, modules=modules, currency=currency, rules=rules
        )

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


def _settings(path: Path) -> tuple[str, ChainRules]:
    """The ``currency`` and the ``[composition]`` rules of a library's ``library.toml`` (""
    and the default rules when there is no such file)."""
    if not path.exists():
        return "", ChainRules()
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise LibraryError(f"{path}: cannot read it as TOML ({e})") from e
    for key in data:
        if key not in ("currency", "composition"):
            raise LibraryError(f"{path}: {key}: unknown key; valid keys: currency, composition")
    currency = data.get("currency", "")
    if not isinstance(currency, str):
        raise LibraryError(f'{path}: currency: must be a string such as "EUR", got {currency!r}')
    return currency, _rules(path, data.get("composition", {}))


def _rules(path: Path, table: object) -> ChainRules:
    """The chain rules of a ``[composition]`` table."""
    if not isinstance(table, dict):
        raise LibraryError(f"{path}: composition: must be a table ([composition])")
    values: dict[str, object] = {}
    for key, value in table.items():
        if key not in RULE_KEYS:
            valid = ", ".join(RULE_KEYS)
            raise LibraryError(f"{path}: composition.{key}: unknown key; valid keys: {valid}")
        if key == "before_end_effector":
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise LibraryError(
                    f"{path}: composition.{key}: must be a list of module names, got {value!r}"
                )
            values[key] = frozenset(value)
        elif isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 64:
            raise LibraryError(
                f"{path}: composition.{key}: must be an integer in [0, 64] ({RULE_KEYS[key]}), "
                f"got {value!r}"
            )
        else:
            values[key] = value
    try:
        return ChainRules(**values)  # type: ignore[arg-type]
    except CompositionError as e:
        raise LibraryError(f"{path}: composition: {e}") from e


def load_library(path: Path | str | None = None) -> ModuleLibrary:
    """Load a module library folder; the shipped ``paper`` library when ``path`` is None."""
    return ModuleLibrary.load(path)
