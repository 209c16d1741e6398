"""Pydantic's validation errors as one line naming the key (and, for a file, its line)."""

from __future__ import annotations

import difflib
import functools
import re
import reprlib
from collections.abc import Mapping
from typing import Any, Literal, get_args, get_origin

from pydantic import BaseModel, ValidationError

MAX_ERROR_CHARS = 300

# tags of the tagged unions (fading model, battery kind, traffic model): never key names
_UNION_TAGS = (
    "rician",
    "rayleigh",
    "nakagami",
    "none",
    "linear",
    "peukert",
    "kibam",
    "fixed",
    "poisson",
)
_UNION_ERRORS = (
    "union_tag_not_found",
    "union_tag_invalid",
    "invalid_tag",
    "model_type",
    "model_attributes_type",
    "dict_type",
)
# errors whose key is in their context (model-level checks of one field)
_KEYED = ("bool_number", "too_large", "set_value")
_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 60
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 6
_REPR.maxlevel = 3
_KEY_FIRST = re.compile(r"^[a-z_][a-z0-9_]*(\.[a-z0-9_]+)+\b")


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation can hold (union members, optional, tuples)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for a in get_args(annotation) for m in _models_in(a)]


def _union_tag(members: list[type[BaseModel]]) -> tuple[str, tuple[str, ...]] | None:
    """The tag key (a Literal field every member has, with values no two members share) and
    all its values."""
    for name in members[0].model_fields:
        choices: list[str] = []
        for m in members:
            f = m.model_fields.get(name)
            if f is None or get_origin(f.annotation) is not Literal:
                break
            choices.extend(get_args(f.annotation))
        else:
            if len(set(choices)) == len(choices):  # a discriminator: one value per member
                return name, tuple(choices)
    return None


def _root() -> type[BaseModel]:
    from wsnsim.config.root import Config

    return Config


@functools.cache
def _unions(model: type[BaseModel] | None = None, prefix: str = "") -> dict:
    """Dotted key -> (tag key, choices) of every tagged union in the config (fading, battery,
    traffic and any added later)."""
    out: dict[str, tuple[str, tuple[str, ...]]] = {}
    for name, f in (model or _root()).model_fields.items():
        if get_origin(f.annotation) in (tuple, dict):
            continue  # sweep figures and axes: indexed locations
        members = _models_in(f.annotation)
        tag = _union_tag(members) if len(members) > 1 else None
        if tag:
            out[prefix + name] = tag
        for m in members:
            out |= _unions(m, f"{prefix}{name}.")
    return out


def _keys_at(loc: tuple[Any, ...]) -> list[str]:
    """The keys of the section that pydantic error location `loc` ends in (its last part is
    the key), following union members by the tags in `loc`."""
    models = [_root()]
    for part in loc:
        inner = [m for model in models if (f := model.model_fields.get(str(part))) is not None
                 for m in _models_in(f.annotation)]  # fmt: skip
        tagged = [m for m in models if part in _literals(m)]
        models = inner or tagged or models
    return sorted({k for m in models for k in m.model_fields})


def _literals(model: type[BaseModel]) -> set[Any]:
    return {a for f in model.model_fields.values() if get_origin(f.annotation) is Literal
            for a in get_args(f.annotation)}  # fmt: skip


def _unknown_key(loc: tuple[Any, ...], key: str) -> str:
    """`unknown key`, with the nearest real key of that section if one is near."""
    if ":" in key:
        a, _, b = key.partition(":")
        return f"unknown key (YAML needs a space after the colon: write {a}: {b.strip()})"
    keys = _keys_at(loc[:-1])
    near = difflib.get_close_matches(key, keys, n=1)
    return f"unknown key; did you mean {near[0]}?" if near else "unknown key"


def _union_message(loc: str, tag: tuple[str, tuple[str, ...]], got: Any) -> str:
    key, choices = tag
    msg = (
        f"{loc}: needs {key}: one of {', '.join(choices)}, e.g. "
        f"--set '{loc}={{{key}: {choices[min(1, len(choices) - 1)]}}}'"
    )
    colon = [k for k in got if isinstance(k, str) and ":" in k] if isinstance(got, dict) else []
    if colon:
        a, _, b = colon[0].partition(":")
        msg += (
            f"; YAML reads {colon[0][:40]!r} as one key because there is no space after the "
            f"colon: write {{{a}: {b.strip()}}}"
        )
    elif isinstance(got, str) and got in choices:
        msg += f"; {got!r} alone is not a section: write {loc}={{{key}: {got}}}"
    elif isinstance(got, dict) and key in got:
        msg += f" (got {key}: {_REPR.repr(got[key])})"
    elif not isinstance(got, dict):
        msg += f" (got {_REPR.repr(got)})"
    return msg


def _is_type_name(part: object) -> bool:
    """A union member's type in an error location (`float`, `tuple[float, ...]`)."""
    return isinstance(part, str) and (part in ("float", "int", "str", "bool") or "[" in part)


def bounded(msg: str) -> str:
    """`msg` on one line of at most MAX_ERROR_CHARS characters."""
    msg = " ".join(msg.split())
    return msg if len(msg) <= MAX_ERROR_CHARS else msg[: MAX_ERROR_CHARS - 3] + "..."


def _key_path(e: Mapping[str, Any]) -> list[str]:
    """The config keys of an error location, without pydantic's union tags
    (`fading.rician.k_factor` -> `fading.k_factor`)."""
    parts = [
        str(p)
        for p in e["loc"]
        if not str(p).startswith("function-") and p not in _UNION_TAGS and not _is_type_name(p)
    ]
    if e["type"] in _KEYED:
        parts.append(str((e.get("ctx") or {})["key"]))
    return parts


def format_error(
    err: ValidationError, source: str = "", lines: Mapping[tuple[str, ...], int] | None = None
) -> str:
    """One line naming the key: the most specific of pydantic's errors. `lines`: the line of
    each key path in the file `source` the config came from, named before the key."""
    e = max(err.errors(), key=lambda e: len(e["loc"]))
    parts = _key_path(e)
    line = (lines or {}).get(tuple(parts))
    where = f"{source}: line {line}: " if line else ""
    got = e.get("input")
    unions = _unions()
    if e["type"] == "extra_forbidden" and ":" in parts[-1] and ".".join(parts[:-1]) in unions:
        loc = ".".join(parts[:-1])
        return bounded(where + _union_message(loc, unions[loc], {parts[-1]: None}))
    loc = ".".join(parts)
    if loc in unions and e["type"] in _UNION_ERRORS:
        return bounded(where + _union_message(loc, unions[loc], got))
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden":
        msg = _unknown_key(tuple(e["loc"]), parts[-1])
    elif e["type"] == "missing":
        msg = "required key is missing"
    tail = (
        ""
        if e["type"] in ("extra_forbidden", "missing", *_KEYED) or isinstance(got, dict)
        else f" (got {_REPR.repr(got)})"
    )
    if _KEY_FIRST.match(msg) and e["type"] == "value_error":
        return bounded(f"{where}{msg}{tail}")  # the message names its keys
    return bounded(f"{where}{loc or 'config'}: {msg}{tail}")
