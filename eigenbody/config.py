"""The effective configuration of a run: one parameters dataclass per stage.

A configuration is a :class:`Config`: a mapping from section name
(``carve``, ``segment``, ``register``, ``silhouette``, ``pipeline``) to an
instance of that stage's parameters dataclass. The dataclasses are the only
place a default is written; this module reads the fields (name, type,
default, docstring) from them to

* build command-line options (``--carve.voxel-size-m 0.02``),
* read config files (JSON, or TOML through :mod:`tomllib`) with one table per
  section, rejecting unknown sections and keys with a message naming the file,
* print the effective configuration (:func:`dump_config`).

Precedence: dataclass defaults < config file (``--config FILE``) < options.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import re
import tomllib
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, is_dataclass, replace
from pathlib import Path

import numpy as np

from capture import EigenbodyError

__all__ = [
    "PipelineParams",
    "Config",
    "stage_sections",
    "default_config",
    "add_config_arguments",
    "config_from_args",
    "load_config_file",
    "apply_overrides",
    "config_to_dict",
    "dump_config",
    "field_help",
    "params_table",
]


@dataclass(frozen=True)
class PipelineParams:
    """Parameters of the end-to-end pipeline itself (not of a stage).

    Parameters
    ----------
    model : str
        Body model given to ``register``: a name it ships (``human``) or a
        path to a JSON/TOML body-graph spec.
    pictures : bool
        Write the per-frame pictures (labelled voxels, skeleton overlays,
        eigenspace plot). Turning them off makes large runs faster.
    mesh : bool
        Write a surface mesh (PLY) of the carved volume per frame.
    overlay_cameras : int
        Number of camera views the skeleton is drawn on, per frame.
    clean_silhouettes : bool
        Clean the capture's masks before carving with capture.clean_mask and
        the [silhouette] section's clean-up fields (open_px, close_px,
        dilate_px, erode_px, keep_largest, min_component_px, fill_holes). The
        section's extraction fields (method, thresholds, background) are used
        where silhouettes are made from images (eigenbody import).
    min_voxel_neighbours : int
        Before segmentation, voxels with fewer occupied 26-neighbours than
        this are removed, repeatedly (one-voxel spurs of the visual hull,
        which otherwise capture an eigenvector each), and the largest
        component is kept; removed voxels take the label of the nearest
        labelled voxel. 0 disables (the paper's method as written).
    bounds_m : tuple of float
        World box to carve, metres: six values ``xmin, ymin, zmin, xmax, ymax,
        zmax``. Empty (the default): the box around the silhouette cones'
        intersection. A box cuts off what is outside it, e.g. a statue's
        plinth or a floor that the masks keep. On the command line write it
        with ``=`` (``--pipeline.bounds-m=-1,-1,0,1,1,2``), since the values
        may start with a minus.
    """

    model: str = "human"
    pictures: bool = True
    mesh: bool = True
    overlay_cameras: int = 2
    clean_silhouettes: bool = False
    min_voxel_neighbours: int = 6
    bounds_m: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        b = tuple(self.bounds_m)
        if b and (len(b) != 6 or not all(np.isfinite(b)) or not all(b[k] < b[k + 3] for k in range(3))):
            raise EigenbodyError(
                "--pipeline.bounds-m: expected six numbers xmin,ymin,zmin,xmax,ymax,zmax (metres) with "
                f"each min below its max, got {b}"
            )

    def carve_bounds(self):
        """``(lo (3,), hi (3,))`` world metres for ``carve.carve_frame``, or None (automatic)."""
        if not self.bounds_m:
            return None
        b = np.asarray(self.bounds_m, np.float64)
        return b[:3], b[3:]


# section name -> (module, class name). Imported lazily so that the stages'
# own import rules hold; a section whose class does not exist (a stage that
# has not landed, or an optional one) is left out.
_SECTION_SOURCES: tuple[tuple[str, str, str], ...] = (
    ("silhouette", "capture", "SilhouetteParams"),
    ("carve", "carve", "CarveParams"),
    ("segment", "segment", "SegmentParams"),
    ("register", "register", "RegisterParams"),
)


def stage_sections() -> dict[str, type]:
    """Section name -> parameters dataclass, in pipeline order.

    The stage classes are imported from the stage packages; ``pipeline`` is
    :class:`PipelineParams`.
    """
    out: dict[str, type] = {}
    for name, module, cls_name in _SECTION_SOURCES:
        try:
            mod = importlib.import_module(module)
        except ImportError:
            continue
        cls = getattr(mod, cls_name, None)
        if cls is not None and is_dataclass(cls):
            out[name] = cls
    out["pipeline"] = PipelineParams
    return out


class Config(Mapping):
    """Section name -> parameters dataclass instance (immutable).

    ``config["carve"]`` is a ``carve.CarveParams``; ``config.carve`` works too.
    """

    def __init__(self, sections: Mapping[str, object]):
        for name, value in sections.items():
            if not is_dataclass(value) or isinstance(value, type):
                raise EigenbodyError(
                    f"config: section {name!r} must be a dataclass instance, got {type(value).__name__}"
                )
        self._sections = dict(sections)

    def __getitem__(self, name: str):
        return self._sections[name]

    def __getattr__(self, name: str):
        try:
            return self.__dict__["_sections"][name]
        except KeyError:
            raise AttributeError(name) from None

    def __iter__(self):
        return iter(self._sections)

    def __len__(self) -> int:
        return len(self._sections)

    def replace(self, **sections) -> Config:
        """A copy with whole sections replaced."""
        new = dict(self._sections)
        new.update(sections)
        return Config(new)

    def __repr__(self) -> str:
        return f"Config({self._sections!r})"

    # Config travels to worker processes: pickle the plain mapping.
    def __getstate__(self):
        return self._sections

    def __setstate__(self, state):
        self._sections = state


def default_config(sections: Mapping[str, type] | None = None) -> Config:
    """Every section at its dataclass defaults."""
    sections = stage_sections() if sections is None else sections
    return Config({name: cls() for name, cls in sections.items()})


# ------------------------------------------------------------------ types
def _hints(cls: type) -> dict[str, object]:
    try:
        return typing.get_type_hints(cls)
    except Exception:  # unresolvable annotation: fall back to the raw ones
        return {f.name: f.type for f in fields(cls)}


def _strip_optional(tp) -> tuple[object, bool]:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return args[0], True
    return tp, False


def _type_name(tp) -> str:
    base, optional = _strip_optional(tp)
    name = getattr(base, "__name__", None) or str(base).replace("typing.", "")
    if typing.get_origin(base) is not None:
        name = str(base).replace("typing.", "")
    return f"{name} or none" if optional else name


def _convert(value, tp, where: str):
    """Convert ``value`` (from a file or the command line) to the field type ``tp``."""
    base, optional = _strip_optional(tp)
    if value is None or (optional and isinstance(value, str) and value.lower() in ("none", "null")):
        if optional or value is None and base is object:
            return None
        raise EigenbodyError(f"{where}: expected {_type_name(tp)}, got none")
    origin = typing.get_origin(base)
    try:
        if base is bool:
            if isinstance(value, bool):
                return value
            if isinstance(value, str) and value.lower() in ("true", "yes", "1", "on"):
                return True
            if isinstance(value, str) and value.lower() in ("false", "no", "0", "off"):
                return False
            raise ValueError
        if base is int:
            if isinstance(value, bool):
                raise ValueError
            if isinstance(value, float) and not value.is_integer():
                raise ValueError
            return int(value)
        if base is float:
            if isinstance(value, bool):
                raise ValueError
            return float(value)
        if base is str:
            if not isinstance(value, str):
                raise ValueError
            return value
        if origin is typing.Literal:
            allowed = typing.get_args(base)
            for a in allowed:
                if value == a or (isinstance(value, str) and str(a) == value):
                    return a
            raise EigenbodyError(
                f"{where}: expected one of {', '.join(map(repr, allowed))}, got {value!r}"
            )
        if origin is tuple:
            args = typing.get_args(base)
            if isinstance(value, str):
                value = [v for v in re.split(r"[,\s]+", value.strip("()[] ")) if v]
            if not isinstance(value, list | tuple):
                raise ValueError
            if len(args) == 2 and args[1] is Ellipsis:
                return tuple(_convert(v, args[0], where) for v in value)
            if args and len(args) != len(value):
                raise EigenbodyError(f"{where}: expected {len(args)} values, got {len(value)}")
            if not args:
                return tuple(value)
            return tuple(_convert(v, a, where) for v, a in zip(value, args, strict=True))
    except EigenbodyError:
        raise
    except (TypeError, ValueError):
        raise EigenbodyError(f"{where}: expected {_type_name(tp)}, got {value!r}") from None
    # anything else (dicts, enums, ...) is taken as given, from JSON when a string
    if isinstance(value, str) and base not in (str, object):
        try:
            return json.loads(value)
        except json.JSONDecodeError:
            return value
    return value


# --------------------------------------------------------------- docstrings
def _doc_fields(cls: type) -> dict[str, str]:
    """Field descriptions from a numpydoc ``Parameters``/``Attributes`` section."""
    lines = (cls.__doc__ or "").expandtabs().splitlines()
    out: dict[str, str] = {}
    in_section = False
    current: list[str] = []
    indent = None
    for i, line in enumerate(lines):
        stripped = line.strip()
        nxt = lines[i + 1].strip() if i + 1 < len(lines) else ""
        is_title = bool(stripped) and bool(nxt) and set(nxt) == {"-"}
        if is_title:
            in_section = stripped in ("Parameters", "Attributes")
            current, indent = [], None
            continue
        if not in_section or not stripped or set(stripped) == {"-"}:
            continue
        lead = len(line) - len(line.lstrip())
        if indent is None or lead <= indent:
            indent = lead
            current = [n.strip() for n in stripped.split(":", 1)[0].split(",") if n.strip()]
            for name in current:
                out.setdefault(name, "")
        else:
            for name in current:
                out[name] = (out[name] + " " + stripped).strip()
    return out


def _attribute_docstrings(cls: type) -> dict[str, str]:
    """Docstrings written as a string literal right after a field (PEP 257 style)."""
    import ast
    import inspect
    import textwrap

    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError, SyntaxError):
        return {}
    out: dict[str, str] = {}
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    for node, nxt in zip(body, body[1:], strict=False):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(nxt, ast.Expr)
            and isinstance(nxt.value, ast.Constant)
            and isinstance(nxt.value.value, str)
        ):
            out[node.target.id] = nxt.value.value
    return out


def field_help(cls: type, f: dataclasses.Field) -> str:
    """Help text of a field.

    From ``field(metadata={"help": ...})``, else the class docstring's
    numpydoc entry, else a string literal written after the field.
    """
    text = (f.metadata.get("help") or f.metadata.get("doc")) if f.metadata else None
    if not text:
        text = _doc_fields(cls).get(f.name, "")
    if not text:
        text = _attribute_docstrings(cls).get(f.name, "")
    return " ".join(str(text).replace("``", "").split())


def _default_of(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        return f.default_factory()  # type: ignore[misc]
    return dataclasses.MISSING


def _metavar(base) -> str:
    origin = typing.get_origin(base)
    if origin is tuple:
        return "V,V,..."
    if origin is typing.Literal:
        return "{" + ",".join(str(a) for a in typing.get_args(base)) + "}"
    return getattr(base, "__name__", "VALUE").upper()


def _option_name(section: str, field_name: str) -> str:
    return f"--{section}.{field_name.replace('_', '-')}"


def _dest(section: str, field_name: str) -> str:
    return f"cfg__{section}__{field_name}"


# ------------------------------------------------------------ command line
def add_config_arguments(
    parser: argparse.ArgumentParser, sections: Mapping[str, type] | None = None
) -> None:
    """Add ``--config FILE``, ``--print-config`` and one option per stage parameter.

    Options default to "not given" (``argparse.SUPPRESS``): the effective
    default is read from the dataclass in :func:`config_from_args`, so the
    help text shows the dataclass default and nothing else holds one.
    """
    sections = stage_sections() if sections is None else sections
    parser.add_argument(
        "--config",
        metavar="FILE",
        default=None,
        help="config file (.json or .toml) with one table per section "
        f"({', '.join(sections)}); options given on the command line win",
    )
    parser.add_argument(
        "--print-config",
        action="store_true",
        help="print the effective configuration (TOML) and exit",
    )
    for section, cls in sections.items():
        group = parser.add_argument_group(
            f"{section} parameters ({cls.__module__.split('.')[0]}.{cls.__name__})"
        )
        hints = _hints(cls)
        for f in fields(cls):
            if not f.init or f.name.startswith("_"):
                continue
            tp = hints.get(f.name, f.type)
            default = _default_of(f)
            help_text = field_help(cls, f)
            shown = "required" if default is dataclasses.MISSING else repr(default)
            help_text = f"{help_text} [{_type_name(tp)}; default {shown}]".strip()
            help_text = help_text.replace("%", "%%")
            base, _ = _strip_optional(tp)
            kwargs: dict = dict(dest=_dest(section, f.name), default=argparse.SUPPRESS, help=help_text)
            if base is bool:
                kwargs["action"] = argparse.BooleanOptionalAction
            else:
                kwargs["metavar"] = _metavar(base)
            group.add_argument(_option_name(section, f.name), **kwargs)


def _cli_overrides(args: argparse.Namespace, sections: Mapping[str, type]) -> dict[str, dict]:
    out: dict[str, dict] = {}
    for key, value in vars(args).items():
        if not key.startswith("cfg__"):
            continue
        _, section, name = key.split("__", 2)
        if section in sections:
            out.setdefault(section, {})[name] = value
    return out


def load_config_file(path: str | Path) -> dict[str, dict]:
    """Read a JSON or TOML config file into ``{section: {field: value}}``.

    The sections and keys are checked by :func:`apply_overrides`.
    """
    path = Path(path)
    if not path.is_file():
        raise EigenbodyError(f"{path}: config file not found")
    suffix = path.suffix.lower()
    try:
        if suffix == ".toml":
            with path.open("rb") as fh:
                data = tomllib.load(fh)
        elif suffix == ".json":
            data = json.loads(path.read_text(encoding="utf-8"))
        else:
            raise EigenbodyError(
                f"{path}: config file must end in .json or .toml, got {suffix or 'no suffix'!r}"
            )
    except tomllib.TOMLDecodeError as exc:
        raise EigenbodyError(f"{path}: not valid TOML: {exc}") from exc
    except json.JSONDecodeError as exc:
        raise EigenbodyError(
            f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
        ) from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise EigenbodyError(f"{path}: cannot read config file: {exc}") from exc
    if not isinstance(data, dict):
        raise EigenbodyError(f"{path}: expected a table of sections, got {type(data).__name__}")
    for section, table in data.items():
        if not isinstance(table, dict):
            raise EigenbodyError(
                f"{path}: section {section!r} must be a table of parameters, got {table!r}"
            )
    return data


def apply_overrides(config: Config, overrides: Mapping[str, Mapping], source: str) -> Config:
    """Return ``config`` with ``{section: {field: value}}`` applied.

    ``source`` names where the values came from (a file, "command line") for
    error messages. Keys may use ``-`` or ``_``.
    """
    new = dict(config)
    for section, table in overrides.items():
        if section not in new:
            raise EigenbodyError(
                f"{source}: unknown config section {section!r}; known sections are "
                f"{', '.join(new)}"
            )
        params = new[section]
        cls = type(params)
        hints = _hints(cls)
        names = {f.name for f in fields(cls) if f.init}
        changes = {}
        for key, value in table.items():
            name = str(key).replace("-", "_")
            if name not in names:
                close = [n for n in sorted(names) if n.split("_")[0] == name.split("_")[0]]
                hint = f" (did you mean {', '.join(close)}?)" if close else ""
                raise EigenbodyError(
                    f"{source}: unknown key {key!r} in section [{section}]{hint}; "
                    f"{cls.__name__} has {', '.join(sorted(names))}"
                )
            changes[name] = _convert(value, hints.get(name, object), f"{source}: [{section}] {key}")
        try:
            new[section] = replace(params, **changes)
        except (TypeError, ValueError) as exc:
            raise EigenbodyError(f"{source}: invalid [{section}] parameters: {exc}") from exc
    return Config(new)


def config_from_args(
    args: argparse.Namespace, sections: Mapping[str, type] | None = None
) -> Config:
    """The effective config: dataclass defaults, then ``--config FILE``, then options."""
    sections = stage_sections() if sections is None else sections
    config = default_config(sections)
    path = getattr(args, "config", None)
    if path:
        config = apply_overrides(config, load_config_file(path), str(path))
    cli = _cli_overrides(args, sections)
    if cli:
        config = apply_overrides(config, cli, "command line")
    return config


# -------------------------------------------------------------------- output
def _plain(value):
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if hasattr(value, "item") and callable(value.item):  # numpy scalar
        return value.item()
    if hasattr(value, "value") and type(value).__module__ != "builtins":  # enum
        return value.value
    if isinstance(value, Path):
        return str(value)
    return value


def config_to_dict(config: Config) -> dict[str, dict]:
    """Plain ``{section: {field: value}}`` (JSON-serialisable)."""
    return {name: _plain(params) for name, params in config.items()}


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return json.dumps(str(v))


def params_table(cls: type, params: object | None = None) -> str:
    """A Markdown table of a parameters dataclass: name, value, help text.

    ``params`` (an instance of ``cls``) gives the values; by default the
    dataclass's own defaults. The docs' parameter tables are this output
    (``eigenbody config --format markdown --section NAME``), and a test
    checks them against it, so they cannot go stale.
    """
    params = cls() if params is None else params
    rows = ["| parameter | default | what it does |", "|---|---|---|"]
    for f in fields(cls):
        text = field_help(cls, f).replace("|", "\\|")
        rows.append(f"| `{f.name}` | `{getattr(params, f.name)!r}` | {text} |")
    return "\n".join(rows) + "\n"


def dump_config(config: Config, fmt: str = "toml", sections: Sequence[str] | None = None) -> str:
    """The config as TOML (``None`` fields are written as comments), JSON or Markdown tables.

    ``sections`` restricts the output to those sections (all by default).
    """
    if sections:
        unknown = [s for s in sections if s not in config]
        if unknown:
            raise EigenbodyError(f"--section: unknown section {unknown[0]!r}; expected one of {', '.join(config)}")
        config = Config({s: config[s] for s in sections})
    if fmt == "markdown":
        return "\n".join(f"### `{type(prm).__name__}` ({name})\n\n{params_table(type(prm), prm)}"
                         for name, prm in config.items())
    data = config_to_dict(config)
    if fmt == "json":
        return json.dumps(data, indent=2) + "\n"
    if fmt != "toml":
        raise EigenbodyError(f"config format must be 'toml', 'json' or 'markdown', got {fmt!r}")
    lines = []
    for section, table in data.items():
        lines.append(f"[{section}]")
        for key, value in table.items():
            if value is None:
                lines.append(f"# {key} = (none)")
            else:
                lines.append(f"{key} = {_toml_value(value)}")
        lines.append("")
    return "\n".join(lines)
