"""YAML at the edge: reading config files (each key's line kept for error messages), `--set`
overrides, validation into a `Config`, and the resolved config written back as YAML."""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from wsnsim.config.base import ConfigError
from wsnsim.config.errors import _REPR, bounded, format_error
from wsnsim.config.root import Config

MAX_FILE_BYTES = 1 << 20  # a config file; the shipped ones are a few kB
MAX_YAML_NODES = 50_000  # nodes of a document with its aliases expanded (an alias bomb has 1e9)
MAX_YAML_DEPTH = 64

Lines = dict[tuple[str, ...], int]  # key path (list items by index) -> line in its file

_SafeBase: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml: 50x faster parsing
# YAML 1.2 reads `1e-3` as a float (1.1 wants `1.0e-3`)
_FLOAT = re.compile(r"^[-+]?(?:\d[\d_]*)?(?:\.\d*)?[eE][-+]?\d+$")


class _Loader(_SafeBase):
    """The safe loader (libyaml's when installed), reading `1e-3` as a float as YAML 1.2 does
    and refusing duplicate keys. `_load_yaml` also refuses documents whose aliases expand
    past MAX_YAML_NODES nodes, before anything is constructed."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: dict[Any, yaml.Node] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                first = seen.setdefault(key, key_node)
            except TypeError:
                continue  # unhashable: the base class says so
            if first is not key_node:
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"duplicate key {str(key)[:40]!r} (first at line {first.start_mark.line + 1})",
                    key_node.start_mark,
                )
        return super().construct_mapping(node, deep)


_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


class _Dumper(yaml.SafeDumper):
    """Sections as blocks, lists of numbers and points on one line, and the strings `_Loader`
    would read as floats quoted (`'1e5'`), so a dump loads back."""


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    """A list of scalars, or of lists of scalars (points), on one line; others as blocks."""
    flat = all(
        not isinstance(v, dict | list)
        or (isinstance(v, list) and all(not isinstance(x, dict | list) for x in v))
        for v in data
    )
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flat)


_Dumper.add_representer(list, _represent_list)
_Dumper.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


def _expanded_size(root: yaml.Node | None) -> int:
    """Nodes of the document with every alias expanded, computed without expanding them."""
    sizes: dict[int, int] = {}
    open_: set[int] = set()

    def size(node: yaml.Node, depth: int) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in open_:
            raise yaml.YAMLError("a recursive alias (a node that contains itself)")
        if depth > MAX_YAML_DEPTH:
            raise yaml.YAMLError(f"nested deeper than {MAX_YAML_DEPTH} levels")
        open_.add(key)
        n = 1
        if isinstance(node, yaml.SequenceNode):
            n += sum(size(child, depth + 1) for child in node.value)
        elif isinstance(node, yaml.MappingNode):
            n += sum(size(k, depth + 1) + size(v, depth + 1) for k, v in node.value)
        open_.discard(key)
        if n > MAX_YAML_NODES:
            raise yaml.YAMLError(f"more than {MAX_YAML_NODES} nodes with its aliases expanded")
        sizes[key] = n
        return n

    return 0 if root is None else size(root, 0)


def _key_lines(
    node: yaml.Node | None, path: tuple[str, ...] = (), out: Lines | None = None
) -> Lines:
    """The line (from 1) of every key and list item under `node`, by key path. Called after
    `_expanded_size`, so the walk is bounded."""
    out = {} if out is None else out
    if isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            if isinstance(key, yaml.ScalarNode) and key.tag != "tag:yaml.org,2002:merge":
                out.setdefault((*path, str(key.value)), key.start_mark.line + 1)
                _key_lines(value, (*path, str(key.value)), out)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            out.setdefault((*path, str(i)), item.start_mark.line + 1)
            _key_lines(item, (*path, str(i)), out)
    return out


def _yaml_problem(err: BaseException) -> str:
    """One short line for a YAML error: its problem and line."""
    if isinstance(err, RecursionError):
        return f"nested deeper than {MAX_YAML_DEPTH} levels"
    if isinstance(err, yaml.MarkedYAMLError) and err.problem:
        mark = err.problem_mark
        where = f"line {mark.line + 1}: " if mark is not None else ""
        return f"{where}{err.problem}"
    return (str(err).splitlines() or ["invalid"])[0]


def _load_yaml(text: str, lines: Lines | None = None) -> Any:
    """Parse YAML text with `_Loader` (raises yaml.YAMLError or RecursionError): compose the
    node graph, measure it with aliases expanded (without expanding them), note each key's
    line in `lines` if given, then construct."""
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        _expanded_size(node)
        if lines is not None:
            _key_lines(node, (), lines)
        return None if node is None else loader.construct_document(node)
    finally:
        loader.dispose()


def validate(data: Mapping[str, Any]) -> Config:
    """Validate a plain mapping into a frozen `Config`, or raise a one-line ConfigError."""
    return _validate(data)


def _validate(data: Mapping[str, Any], source: str = "", lines: Lines | None = None) -> Config:
    """`validate`; an error in a key `lines` has names the file `source` and the line."""
    try:
        return Config.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_error(err, source, lines)) from None


def parse_overrides(items: Iterable[str]) -> list[tuple[str, Any]]:
    """Parse `a.b.c=VALUE` strings; VALUE is YAML (so `1e-3`, `[1, 2]`, `rayleigh` work)."""
    out = []
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. mission.duration_s=50")
        try:
            value = _load_yaml(raw) if raw.strip() else None
        except (yaml.YAMLError, RecursionError) as err:
            raise ConfigError(
                bounded(
                    f"--set {key}: value {_REPR.repr(raw)} is not valid YAML ({_yaml_problem(err)})"
                )
            ) from None
        out.append((key.strip(), value))
    return out


def apply_overrides(data: Mapping[str, Any], overrides: Iterable[tuple[str, Any]]) -> dict:
    """Return a deep copy of `data` with dotted keys set (sections created as needed)."""
    out: dict = copy.deepcopy(dict(data))
    for key, value in overrides:
        node = out
        *parents, leaf = key.split(".")
        for p in parents:
            child = node.get(p)
            if child is None:
                child = node[p] = {}
            if not isinstance(child, dict):
                raise ConfigError(f"{key}: {p} is a value, not a section")
            node = child
        node[leaf] = value
        # a new layout replaces the other kind, so `--set sensors.random.count=10` just works
        if parents == ["sensors"] and leaf in ("positions_m", "random"):
            node.pop("random" if leaf == "positions_m" else "positions_m", None)
        elif parents[:2] == ["sensors", "random"]:
            out["sensors"].pop("positions_m", None)
    return out


def _read_marked(path: str | Path) -> tuple[dict, Lines]:
    """`read_yaml`, and the line of each key path in the file."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as err:
        raise ConfigError(f"{path}: cannot read ({err.strerror})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ConfigError(f"{path}: larger than {MAX_FILE_BYTES >> 20} MB; not a config file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte 0x{raw[err.start]:02x} at offset {err.start})"
        ) from None
    lines: Lines = {}
    try:
        data = _load_yaml(text, lines)
    except (yaml.YAMLError, RecursionError) as err:
        raise ConfigError(bounded(f"{path}: not valid YAML ({_yaml_problem(err)})")) from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping of sections")
    return data, lines


def read_yaml(path: str | Path) -> dict:
    """Read a YAML mapping with the safe loader: UTF-8, at most MAX_FILE_BYTES, no duplicate
    keys, aliases expanding to at most MAX_YAML_NODES nodes."""
    return _read_marked(path)[0]


def load_config(path: str | Path, overrides: Iterable[str] = ()) -> Config:
    """Load, override and validate a YAML config file. An error in a key of the file names
    the file and the line; one in a `--set` value names the key only."""
    data, lines = _read_marked(path)
    parsed = parse_overrides(overrides)
    data = apply_overrides(data, parsed)
    for key, _ in parsed:  # no longer the file's: the key, what it holds, its sections
        given = tuple(key.split("."))
        lines = {p: n for p, n in lines.items() if not _nested(p, given)}
    return _validate(data, str(path), lines)


def _nested(a: tuple[str, ...], b: tuple[str, ...]) -> bool:
    """Whether one key path holds the other (or they are the same)."""
    n = min(len(a), len(b))
    return a[:n] == b[:n]


def dump_yaml(config: Config) -> str:
    """The resolved config, every key with its value, as YAML that loads back to `config`."""
    return yaml.dump(
        config.model_dump(mode="json"),
        Dumper=_Dumper,
        sort_keys=False,
        default_flow_style=False,
        allow_unicode=True,
        width=math.inf,
    )
