"""Loading a scenario: YAML files, dicts, ``key.path=value`` overrides, one-line errors."""

from __future__ import annotations

import copy
import math
import os
import re
import textwrap
from importlib import resources
from pathlib import Path
from typing import get_args

import yaml
from pydantic import BaseModel, ValidationError

from taichi_chaff.errors import ConfigError
from taichi_chaff.scenario.schema import Scenario


def error_line(err: ValidationError) -> str:
    """The first error of a pydantic validation as one line: ``key.path: message (got value)``."""
    e = err.errors()[0]
    loc = ".".join(str(p) for p in e["loc"]) or "(top level)"
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden":
        msg = "unknown key"
    shown = e["type"] not in ("missing", "extra_forbidden") and not isinstance(e.get("input"), dict)
    got = f" (got {e.get('input')!r})" if shown else ""
    return f"{loc}: {msg}{got}"


MAX_INPUT_BYTES = 10 * 2**20  # of a scenario, camera or measured-extents file
TAG = "tag:yaml.org,2002:"
# The implicit scalars of the YAML 1.2 core schema: tag -> (pattern, first characters).
# int is tried before float, whose pattern also matches "5".
CORE_SCALARS = {
    "bool": (r"^(?:true|True|TRUE|false|False|FALSE)$", "tTfF"),
    "int": (r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$", "-+0123456789"),
    "float": (r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
              r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$", "-+0123456789."),
}


def _core_resolvers() -> dict:
    """SafeLoader's implicit resolvers with YAML 1.2's bool, int and float in place of
    YAML 1.1's, and without 1.1's dates and ``=``."""
    dropped = {TAG + t for t in (*CORE_SCALARS, "timestamp", "value")}
    out = {ch: [r for r in rs if r[0] not in dropped]
           for ch, rs in yaml.SafeLoader.yaml_implicit_resolvers.items()}
    for tag, (pattern, first) in CORE_SCALARS.items():
        for ch in first:
            out.setdefault(ch, []).append((TAG + tag, re.compile(pattern)))
    return out


def _yaml12_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    text = loader.construct_scalar(node)  # decimal (a leading 0 too), 0o octal or 0x hex
    return int(text, {"0o": 8, "0x": 16}.get(text[:2], 10))


class DuplicateKeyError(yaml.YAMLError):
    def __init__(self, key, first: yaml.Node, again: yaml.Node):
        a, b = first.start_mark.line + 1, again.start_mark.line + 1
        where = f"lines {a} and {b}" if a != b else f"twice on line {a}"
        super().__init__(f"duplicate key {key!r} ({where})")


class StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader with the scalars of the YAML 1.2 core schema (no base 60, no
    ``yes``/``no``/``on``/``off`` booleans, no dates; ``1e-5`` is a float, ``0o17`` and
    ``0x1F`` are integers) and duplicate keys refused."""

    yaml_implicit_resolvers = _core_resolvers()
    yaml_constructors = {**yaml.SafeLoader.yaml_constructors, TAG + "int": _yaml12_int}

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            if key_node.tag == TAG + "merge":  # ``<<``: the keys it merges may be overridden
                continue
            key = self.construct_object(key_node, deep=deep)
            try:
                first = seen.setdefault(key, key_node)
            except TypeError:  # an unhashable key: refused by the base class
                continue
            if first is not key_node:
                raise DuplicateKeyError(key, first, key_node)
        return super().construct_mapping(node, deep)


def load_yaml(stream, label: str):
    """A YAML document (text or an open file) read with ``StrictLoader``; a syntax error or
    a duplicate key is one ConfigError line starting with ``label``."""
    try:
        return yaml.load(stream, Loader=StrictLoader)
    except DuplicateKeyError as exc:
        raise ConfigError(f"{label}: {exc}") from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        why = exc.problem or exc.context or str(exc).splitlines()[0]
        raise ConfigError(f"{label}: not valid YAML{where} ({why})") from None
    except (yaml.YAMLError, ValueError) as exc:  # ValueError: undecodable text, ``!!int x``
        raise ConfigError(f"{label}: not valid YAML ({str(exc).splitlines()[0]})") from None


def check_input_size(path: str | os.PathLike, label: str) -> None:
    """Refuse a file above ``MAX_INPUT_BYTES`` before reading it (ConfigError); a file that
    cannot be looked at is left to its reader."""
    try:
        size = os.stat(path).st_size
    except OSError:
        return
    if size > MAX_INPUT_BYTES:
        raise ConfigError(f"{label}: {size / 2**20:.1f} MB, more than the {MAX_INPUT_BYTES // 2**20} MB "
                          "an input file may have")


def default_scenario_path() -> Path:
    return Path(str(resources.files("taichi_chaff.data") / "scenarios" / "sled_0p7ma.yaml"))


def shipped_scenarios() -> dict[str, Path]:
    """The scenario files shipped in data/scenarios, by name (the file name without .yaml)."""
    return {p.stem: p for p in sorted(default_scenario_path().parent.glob("*.yaml"))}


def resolve_scenario(arg: str) -> str:
    """A scenario argument as a path: an existing file, a path (with a directory or a
    .yaml/.yml suffix) as given, else the name of a shipped scenario."""
    if Path(arg).exists() or Path(arg).name != arg or arg.endswith((".yaml", ".yml")):
        return arg
    shipped = shipped_scenarios()
    if arg not in shipped:
        raise ConfigError(f"unknown scenario {arg!r}: the shipped ones are {', '.join(shipped)} "
                          "(or give the path of a YAML file)")
    return str(shipped[arg])


def read_yaml_mapping(path: str | os.PathLike, label: str | None = None,
                      unreadable: str | None = None) -> dict:
    """A YAML file whose top level is a mapping; every failure is one ConfigError line.

    ``label`` prefixes the messages (default: the path); ``unreadable`` replaces the
    message for a file that cannot be opened.
    """
    label = label or str(path)
    check_input_size(path, label)
    try:
        with open(path, encoding="utf-8") as fh:
            data = load_yaml(fh, label)
    except OSError:
        raise ConfigError(unreadable or f"{label}: cannot read the file") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{label}: top level must be a mapping of keys")
    return data


def section_model(model: type[BaseModel] | None, key: str) -> type[BaseModel] | None:
    """The model of ``model``'s field ``key``: a section's, or a list's items' (None when
    the field holds plain values or is unknown)."""
    if model is None or key not in model.model_fields:
        return None
    todo = [model.model_fields[key].annotation]
    while todo:
        t = todo.pop(0)
        if isinstance(t, type) and issubclass(t, BaseModel):
            return t
        todo += get_args(t)
    return None


def _flat_types(annotation) -> set:
    out, todo = set(), [annotation]
    while todo:
        t = todo.pop()
        if isinstance(t, type):
            out.add(t)
        todo += get_args(t)
    return out


def key_takes_integers(key: str) -> bool:
    """Whether the scenario key ``key`` (as ``--set`` spells it) holds integers only."""
    *path, last = split_key(key)
    model = Scenario
    for p in path:
        model = model if isinstance(p, int) else section_model(model, p)
    if model is None or last not in model.model_fields:
        return False
    types = _flat_types(model.model_fields[last].annotation)
    return int in types and float not in types


def _one_of(model: type[BaseModel] | None, given: dict, section: dict) -> None:
    """Of each exclusive group of ``model`` (its ``ONE_OF``), the keys that ``given`` names
    replace the others in ``section``: those are set to None."""
    for group in getattr(model, "ONE_OF", ()):
        if any(given.get(k) is not None for k in group):
            section.update({k: None for k in group if k not in given})


def split_key(key: str) -> list[str | int]:
    """``cameras[0].focal_length_m`` or ``cameras.0.focal_length_m``: the names and indices."""
    if not re.fullmatch(r"[^.\[\]]+(\[\d+\])*(\.[^.\[\]]+(\[\d+\])*)*", key):
        raise ConfigError(f"--set {key}: expected key.path=value (a list item as cameras.0.key "
                          "or cameras[0].key)")
    parts = re.findall(r"[^.\[\]]+", key)
    return [int(p) if p.isdigit() else p for p in parts]


def _index(node: list, part, key: str) -> int:
    if not isinstance(part, int):
        raise ConfigError(f"--set {key}: {part}: the item of a list is given by its index")
    if not 0 <= part < len(node):
        raise ConfigError(f"--set {key}: index {part} is out of range (the list has {len(node)} item(s))")
    return part


def _child(node, part, key: str):
    """The section or list ``part`` of ``node`` on the way to ``key`` (a missing section made)."""
    if isinstance(node, list):
        return node[_index(node, part, key)]
    if isinstance(node, dict) and not isinstance(part, int):
        child = node.setdefault(part, {})
        if isinstance(child, (dict, list)):
            return child
    raise ConfigError(f"--set {key}: {part} is not a section or a list")


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """Apply ``key.path=value`` strings; the value is parsed as YAML (``load_yaml``). A
    list item is addressed by its index (``cameras.0.key`` or ``cameras[0].key``); a key of
    an exclusive group (``carrier.mach`` / ``carrier.speed_m_s``) replaces the others."""
    data = copy.deepcopy(data)
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set {item!r}: expected key.path=value")
        value = load_yaml(raw, f"--set {key}")
        *path, last = split_key(key)
        node, model = data, Scenario
        for p in path:
            node = _child(node, p, key)
            model = model if isinstance(p, int) else section_model(model, p)
        if isinstance(node, list):
            node[_index(node, last, key)] = value
        elif isinstance(last, int):
            raise ConfigError(f"--set {key}: {path[-1] if path else last} is not a list")
        else:
            node[last] = value
            _one_of(model, {last: value}, node)
    return data


def merge(base: dict, top: dict, model: type[BaseModel] | None = Scenario) -> dict:
    """``top`` over ``base``: mappings merge key by key, lists and scalars replace; a key
    of an exclusive group (``model``'s ``ONE_OF``) that ``top`` gives replaces the others."""
    out = dict(base)
    for key, value in top.items():
        below = base.get(key)
        out[key] = (merge(below, value, section_model(model, key))
                    if isinstance(value, dict) and isinstance(below, dict) else value)
    _one_of(model, top, out)
    return out


def _read_scenario(path: str | os.PathLike) -> dict:
    return read_yaml_mapping(path, unreadable=f"scenario file not found or unreadable: {path}")


def load_scenario(source: str | os.PathLike | dict | Scenario | None = None,
                  overrides: list[str] | None = None) -> Scenario:
    """Scenario from a path or the name of a shipped scenario, None (the embedded sled
    default), a dict over the embedded default (as ``--set`` overrides are) or a Scenario;
    then ``overrides``."""
    if isinstance(source, Scenario):
        data = source.model_dump()
    elif isinstance(source, dict):
        data = merge(_read_scenario(default_scenario_path()), source)
    else:
        data = _read_scenario(default_scenario_path() if source is None else resolve_scenario(str(source)))
    data = apply_overrides(data, overrides or [])
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise ConfigError(error_line(err)) from None


def describe(sc: Scenario) -> str:
    """``sc`` as YAML with every default filled in, each section headed by the summary
    of its docstring and each documented key followed by its description, as comments
    (``taichi-chaff run --print-config``)."""
    return "".join(_lines(sc, sc.resolved(), ""))


def _heading(model: BaseModel, indent: str) -> str:
    """First paragraph of a section's docstring as comment lines."""
    summary = " ".join((type(model).__doc__ or "").strip().split("\n\n")[0].split())
    return "".join(f"{indent}# {line}\n" for line in textwrap.wrap(summary, 88 - len(indent)))


def _lines(model: BaseModel, data: dict, indent: str):
    for key, value in data.items():
        doc = type(model).model_fields[key].description
        comment = f"  # {doc}" if doc else ""
        sub = getattr(model, key)
        if isinstance(sub, BaseModel):
            yield _heading(sub, indent) + f"{indent}{key}:{comment}\n"
            yield from _lines(sub, value, indent + "  ")
        elif isinstance(sub, list) and sub and isinstance(sub[0], BaseModel):
            yield _heading(sub[0], indent) + f"{indent}{key}:{comment}\n"
            for item, item_data in zip(sub, value):  # "- " in place of the first indent
                yield f"{indent}  - " + "".join(_lines(item, item_data, indent + "    "))[len(indent) + 4:]
        else:
            text = yaml.safe_dump(value, default_flow_style=True, width=math.inf)
            text = text.removesuffix("...\n").strip()  # the end marker of a lone scalar
            yield f"{indent}{key}: {text}{comment}\n"
