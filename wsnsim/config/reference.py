"""docs/config.md, generated from the models: every key with its type, default, unit, allowed
values and description (`python -m wsnsim.config docs/config.md`)."""

from __future__ import annotations

import inspect
import math
import types
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import annotated_types as at
import yaml
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from wsnsim.config.base import (
    DESIGN_BYTES_BASE,
    DESIGN_BYTES_PER_NODE,
    DESIGN_BYTES_PER_NODE_SLOT,
    DESIGN_BYTES_PER_SLOT,
    MAX_MISSION_PACKETS,
    MAX_NODE_MISSIONS,
    MAX_PERIOD_SLOTS,
    MAX_POISSON_MEAN,
    MAX_SLOT_BLOCKS,
    MIN_SNR_DB,
)
from wsnsim.config.errors import _models_in, _union_tag
from wsnsim.config.root import Config

# units from the key's suffix (the config's rule: the SI unit is in the name), longest first
_UNITS = (
    ("_mps2", "m/s²"),
    ("_kgpm3", "kg/m³"),
    ("_m2", "m²"),
    ("_radps", "rad/s"),
    ("_mps", "m/s"),
    ("_per_s", "1/s"),
    ("_per_month", "1/month"),
    ("_dbm", "dBm"),
    ("_db", "dB"),
    ("_hz", "Hz"),
    ("_bits", "bit"),
    ("_m", "m"),
    ("_s", "s"),
    ("_j", "J"),
    ("_w", "W"),
    ("_n", "N"),
)
_BOUNDS = ((at.Gt, "gt", ">"), (at.Ge, "ge", "≥"), (at.Lt, "lt", "<"), (at.Le, "le", "≤"))

_PREAMBLE = f"""\
# Config reference

Every key of a wsnsim config: its type, default, unit, allowed values and meaning.
Generated from the models in `wsnsim.config` (`python -m wsnsim.config docs/config.md`);
a test keeps both in step. A key is written in its YAML section or as a dotted
`--set section.key=VALUE` (VALUE is YAML); `wsnsim config CONFIG` prints every key of a
config with its resolved value. Units are in the key names (SI; dB values stay in dB).
Numbers must be finite, at most 1e15 in magnitude (dB keys: 400), and not booleans;
unknown keys are refused. Checks across keys (a whole number of slots, an end point in
reach) are in the descriptions; three more: a design must fit in memory (an upper estimate
of the peak of a whole `wsnsim plan`, {DESIGN_BYTES_BASE / 1e6:.0f} MB +
{DESIGN_BYTES_PER_NODE_SLOT:.0f} B K M + {DESIGN_BYTES_PER_NODE / 1e3:.0f} kB K +
{DESIGN_BYTES_PER_SLOT / 1e3:.0f} kB M for K nodes and M slots, against the machine's physical
memory or its cgroup's limit), each
node's SNR from directly above, P_k beta_0 F^-1(eps) / (sigma^2 Gamma H^alpha), must be at
least {MIN_SNR_DB:g} dB (below what any receiver decodes), and a node no trajectory can fly
over (|w_k - q_0| + |w_k - q_F| > V_max (T - delta_t)) must be able to send its data for the
whole mission from the closest point a trajectory reaches, else the layout is refused with
the least T that flies over it.

`wsnsim simulate`, `run`, a simulating sweep and the simulator itself also check what only
a simulation needs (`wsnsim.config.check_simulation`; `wsnsim plan` does not): the radio's
wake-up shorter than a slot and `simulation.period_s` at least the mission and the wake-up
(missions do not overlap); a datasheet radio that can run the link (its power levels, the
bandwidth and the best planned bit rate); at most {MAX_SLOT_BLOCKS:.0e} fading blocks a
mission and {MAX_PERIOD_SLOTS:.0e} slots a period; at most {MAX_NODE_MISSIONS:.0e}
node-missions (`simulation.missions`, `duration_s`); a run bounded only by deaths must end
within {MAX_NODE_MISSIONS:.0e} node-missions; with `simulation.delay` the packets
one mission generates, all nodes together (Poisson: the 1 - 1e-9 quantile of the count),
are at most {MAX_MISSION_PACKETS:.0e} (each is held in memory, about 60 B); a Poisson mean
is at most {MAX_POISSON_MEAN:.0e} packets per node and mission.
"""


def unit(name: str) -> str:
    """The unit a key's name carries (`altitude_m` -> `m`), or "" for none."""
    return next((u for suffix, u in _UNITS if name.endswith(suffix)), "")


def _strip(annotation: Any) -> tuple[Any, list[Any]]:
    """The annotation without `Annotated`, and its constraints."""
    meta: list[Any] = []
    while get_origin(annotation) is Annotated:
        annotation, *extra = get_args(annotation)
        meta += extra
    flat = []
    for m in meta:
        flat += m.metadata if isinstance(m, FieldInfo) else [m]
    return annotation, flat


def _members(annotation: Any) -> list[Any]:
    return list(get_args(annotation)) if get_origin(annotation) in (Union, types.UnionType) else []


def type_name(annotation: Any) -> str:
    """A field's type in words: number, integer, [number, number], list of number, section..."""
    annotation, _ = _strip(annotation)
    if members := _members(annotation):
        names = [type_name(a) for a in members if a is not type(None)]
        return " or ".join(dict.fromkeys(names)) + (" or null" if type(None) in members else "")
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is Literal:
        return "string"
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"list of {type_name(args[0])}"
        return "[" + ", ".join(type_name(a) for a in args) + "]"
    if origin is dict:
        return f"mapping of {type_name(args[0])} to {type_name(args[1])}"
    if inspect.isclass(annotation) and issubclass(annotation, BaseModel):
        return "section"
    words = {float: "number", int: "integer", bool: "boolean", str: "string"}
    return words.get(annotation, "any")


def allowed(annotation: Any, metadata: Sequence[Any] = ()) -> str:
    """The values a field takes: its choices or bounds, "" when the type says it all."""
    annotation, meta = _strip(annotation)
    meta = [*metadata, *meta]
    if members := _members(annotation):
        parts = [allowed(a, meta) for a in members if a is not type(None)]
        text = " or ".join(dict.fromkeys(p for p in parts if p))
        return f"{text}, or null" if text and type(None) in members else text
    if get_origin(annotation) is Literal:
        return ", ".join(f"`{v}`" for v in get_args(annotation))
    if get_origin(annotation) is tuple:
        inner = {allowed(a) for a in get_args(annotation) if a is not Ellipsis}
        return "each " + inner.pop() if len(inner) == 1 and "" not in inner else ""
    bounds = [f"{sign} {getattr(m, attr):g}" for kind, attr, sign in _BOUNDS for m in meta
              if isinstance(m, kind)]  # fmt: skip
    return ", ".join(bounds)


def _flow(value: Any) -> str:
    text = yaml.safe_dump(value, default_flow_style=True, width=math.inf)
    return f"`{text.strip().removesuffix('...').strip()}`"


def default(field: FieldInfo) -> str:
    """A field's default as YAML, or "required"."""
    if field.is_required():
        return "required"
    if field.default_factory is not None:
        value = field.default_factory()  # type: ignore[call-arg]
        members = _models_in(field.annotation)
        tag = _union_tag(members) if len(members) > 1 else None
        return f"`{{{tag[0]}: {getattr(value, tag[0])}}}`" if tag else "its defaults"
    return _flow(field.default)


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|") or "–"


def _table(model: type[BaseModel], prefix: str) -> str:
    rows = ["| key | type | default | unit | allowed | description |", "|---|---|---|---|---|---|"]
    for name, f in model.model_fields.items():
        cells = (f"`{prefix}{name}`", type_name(f.annotation), default(f), unit(name),
                 allowed(f.annotation, f.metadata), f.description or "")  # fmt: skip
        rows.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    return "\n".join(rows) + "\n"


def _sections(model: type[BaseModel], prefix: str = "") -> Iterator[tuple[str, type[BaseModel]]]:
    """(heading, model) of every section under `model`, depth first."""
    for name, f in model.model_fields.items():
        members = _models_in(f.annotation)
        if not members:
            continue
        origin = get_origin(_strip(f.annotation)[0])
        key = prefix + name
        if origin is dict:
            key += ".<key>"
        elif origin is tuple or any(get_origin(a) is tuple for a in _members(f.annotation)):
            key += "[]"
        tag = _union_tag(members) if len(members) > 1 else None
        for i, m in enumerate(members):
            heading = f"`{key}`" + (f" ({tag[0]}: {tag[1][i]})" if tag else "")
            yield heading, m
            yield from _sections(m, f"{key}.")


def config_reference() -> str:
    """docs/config.md: one section per config section, with a table of its keys (Markdown)."""
    parts = [_PREAMBLE, "\n## top level\n\n", _doc(Config), _table(Config, "")]
    for heading, model in _sections(Config):
        parts += [f"\n## {heading}\n\n", _doc(model), _table(model, heading.split("`")[1] + ".")]
    return "".join(parts)


def _doc(model: type[BaseModel]) -> str:
    text = inspect.cleandoc(model.__dict__.get("__doc__") or "")
    return " ".join(text.split()) + "\n\n" if text else ""


def write_config_reference(path: str | Path) -> Path:
    """Write `config_reference()` to `path`."""
    path = Path(path)
    path.write_text(config_reference())
    return path
