"""Typed YAML loading with errors that name the file, the key and what was expected.

``pydrake.common.yaml.yaml_load_typed`` rejects unknown keys, but when a value fails to
convert it does not say which one. :func:`load_typed` first walks the raw YAML data against the
schema and reports the first mismatch as ``<file>: <key.path>: expected ..., got ...``, then
lets ``yaml_load_typed`` build the object (so Drake's own structs such as
``MultibodyPlantConfig`` load exactly as Drake loads them).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump, yaml_dump_typed, yaml_load_data, yaml_load_typed

from drake_hds.errors import InputError


def _fields(schema) -> dict[str, typing.Any] | None:
    """Field name -> type of a dataclass or a Drake struct bound with serialization."""
    if dataclasses.is_dataclass(schema):
        hints = typing.get_type_hints(schema)
        return {f.name: hints[f.name] for f in dataclasses.fields(schema)}
    bound = getattr(schema, "__fields__", None)
    if isinstance(bound, tuple) and all(hasattr(f, "name") for f in bound):
        return {f.name: f.type for f in bound}
    return None


def _describe(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _key(path: str, name) -> str:
    if isinstance(name, int):
        return f"{path}[{name}]"
    return f"{path}.{name}" if path else str(name)


def check_yaml_data(data, schema, path: str = "") -> None:
    """Raises ValueError("<path>: expected ..., got ...") where ``data`` does not fit ``schema``.

    A dataclass may list keys it no longer has in a class attribute ``REMOVED_KEYS`` (key ->
    what replaced it), or ``REMOVED_KEY_PATTERNS`` (a regular expression the whole key
    matches -> the replacement text, with its groups as in ``re.Match.expand``); such a key is
    reported with that text instead of as unknown.

    Understands dataclasses, Drake's serializable structs, ``list[T]``, ``dict[str, T]``,
    ``Optional``/``Union`` (tagged members chosen by their ``!Tag``), ``float``, ``int``,
    ``str`` and ``bool``. Numbers must be finite where a float is expected.
    """
    where = path or "the document"
    origin = typing.get_origin(schema)
    args = typing.get_args(schema)

    if schema is typing.Any:
        return
    if origin in (typing.Union, types.UnionType):
        members = [a for a in args if a is not type(None)]
        if data is None:
            if type(None) in args:
                return
            raise ValueError(f"{where}: expected a value, got null")
        tag = data.get("_tag") if isinstance(data, dict) else None
        if tag is not None:
            names = [getattr(m, "__name__", str(m)) for m in members]
            for member in members:
                if getattr(member, "__name__", None) == tag.lstrip("!"):
                    check_yaml_data({k: v for k, v in data.items() if k != "_tag"}, member, path)
                    return
            raise ValueError(f"{where}: expected one of the tags {['!' + n for n in names]}, "
                             f"got {tag}")
        if len(members) == 1 or (isinstance(data, dict) and _fields(members[0]) is not None):
            # An untagged mapping is the first member, as yaml_load_typed reads it.
            check_yaml_data(data, members[0], path)
            return
        errors = []
        for member in members:
            try:
                check_yaml_data(data, member, path)
                return
            except ValueError as e:
                errors.append(str(e))
        raise ValueError(errors[0])
    if origin in (list, typing.List, tuple):  # noqa: UP006
        if not isinstance(data, list):
            raise ValueError(f"{where}: expected a list, got {_describe(data)}")
        item = args[0] if args else typing.Any
        for k, value in enumerate(data):
            check_yaml_data(value, item, _key(path, k))
        return
    if origin in (dict, typing.Dict, typing.Mapping):  # noqa: UP006
        if not isinstance(data, dict):
            raise ValueError(f"{where}: expected a mapping, got {_describe(data)}")
        value_type = args[1] if len(args) == 2 else typing.Any
        for name, value in data.items():
            check_yaml_data(value, value_type, _key(path, name))
        return
    fields = _fields(schema)
    if fields is not None:
        if not isinstance(data, dict):
            raise ValueError(
                f"{where}: expected a mapping with keys {sorted(fields)}, got {_describe(data)}"
            )
        for name, value in data.items():
            if name == "_tag":
                continue
            if name not in fields:
                removed = getattr(schema, "REMOVED_KEYS", {})
                if name in removed:
                    raise ValueError(f"{_key(path, name)}: removed: {removed[name]}")
                for pattern, replacement in getattr(schema, "REMOVED_KEY_PATTERNS", {}).items():
                    match = re.fullmatch(pattern, str(name))
                    if match:
                        raise ValueError(f"{_key(path, name)}: removed: "
                                         f"{match.expand(replacement)}")
                raise ValueError(
                    f"{_key(path, name)}: unknown key (expected one of {sorted(fields)})"
                )
            check_yaml_data(value, fields[name], _key(path, name))
        return
    if schema is bool:
        if not isinstance(data, bool):
            raise ValueError(f"{where}: expected true or false, got {_describe(data)}")
        return
    if schema is int:
        if isinstance(data, bool) or not isinstance(data, int):
            raise ValueError(f"{where}: expected an integer, got {_describe(data)}")
        return
    if schema is float:
        number = None
        if isinstance(data, (int, float)) and not isinstance(data, bool):
            number = float(data)
        elif isinstance(data, str):  # YAML 1.1 reads 1e-3 as a string; Drake accepts it
            try:
                number = float(data)
            except ValueError:
                number = None
        if number is None:
            raise ValueError(f"{where}: expected a number, got {_describe(data)}")
        if math.isnan(number):
            raise ValueError(f"{where}: expected a number, got NaN")
        return
    if schema is str:
        if not isinstance(data, str):
            raise ValueError(f"{where}: expected a string, got {_describe(data)}")
        return


def load_typed(
    schema,
    *,
    filename: str | Path | None = None,
    data: str | None = None,
    defaults=None,
    where: str | None = None,
):
    """Loads YAML from a file or a string into ``schema``, layered over ``defaults``.

    ``defaults`` is deep-copied, never modified. Errors are raised as
    :class:`~drake_hds.errors.InputError` prefixed by ``where`` (default: the file name).
    """
    if (filename is None) == (data is None):
        raise TypeError("load_typed: give exactly one of filename and data")
    where = where or (str(filename) if filename is not None else "<yaml>")
    try:
        text = Path(filename).read_text() if filename is not None else data
    except OSError as e:
        raise InputError(f"{where}: cannot read the file ({e.strerror})") from None
    try:
        raw = yaml_load_data(text)
    except Exception as e:  # the YAML parser's own error types
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise InputError(f"{where}: not valid YAML ({first})") from None
    if raw is None:
        raw = {}
    check_unique_keys(text, where)
    try:
        check_yaml_data(raw, schema)
    except ValueError as e:
        raise InputError(f"{where}: {e}") from None
    try:
        return yaml_load_typed(
            schema=schema, data=text if text.strip() else "{}",
            defaults=copy.deepcopy(defaults) if defaults is not None else None,
        )
    except (RuntimeError, ValueError, TypeError) as e:
        raise InputError(f"{where}: {e}") from None


def check_unique_keys(text: str, where: str) -> None:
    """Raises InputError naming the first mapping key that ``text`` gives twice (a YAML parser
    keeps the last one silently)."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return  # not valid YAML: the loader says so
    stack = [(root, "")]
    while stack:
        node, path = stack.pop()
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, value in node.value:
                key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
                if key in seen and key != "<<":
                    raise InputError(f"{where}: {_key(path, key)}: the key is given twice "
                                     f"(again on line {key_node.start_mark.line + 1})")
                seen.add(key)
                stack.append((value, _key(path, key)))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((value, _key(path, k)) for k, value in enumerate(node.value))


def parse_override(text: str, *, key: str = "--set") -> tuple[list[str], typing.Any]:
    """Splits ``"a.b.c=value"`` into (["a", "b", "c"], value parsed as YAML)."""
    name, sep, value = text.partition("=")
    parts = name.strip().split(".")
    if not sep or not all(parts):
        raise InputError(f"{key} {text!r}: expected dotted.key=value")
    try:
        parsed = yaml_load_data(f"value: {value}")["value"] if value.strip() else ""
    except Exception:
        raise InputError(f"{key} {text!r}: the value is not valid YAML") from None
    return parts, parsed


def apply_overrides(obj, overrides: list[str], *, key: str = "--set", prefix: str = ""):
    """Returns a copy of the typed object ``obj`` with ``--set dotted.key=value`` overrides
    applied in order, each layered with ``yaml_load_typed`` so types are checked as in a file.
    Messages name an override as ``key prefix+text`` (``--set spec.skills.Top.tau=[0.2]``).

    A part of the key that is an integer, where the value at that place is a list, indexes
    into that list: ``disturbances.0.start=1.3`` sets the first disturbance's start and keeps
    the rest of the list as it is. (A list in an override replaces the whole list, so the
    override carries the current list, as dumped, with the one item changed.)

    Raises:
        InputError: naming the override, the key and what was expected; an index past the
            end of the list says how many items it has.
    """
    result = obj
    for text in overrides:
        parts, value = parse_override(text, key=key)
        where = f"{key} {prefix}{text}"
        result = load_typed(
            type(obj), data=yaml_dump(_nest(result, parts, value, where)), defaults=result,
            where=where,
        )
    return result


def _nest(obj, parts: list[str], value, where: str) -> dict:
    """The YAML data of one override ``parts = value`` to layer over ``obj``.

    Without a list index on the path, ``{"a": {"b": value}}``. With one, the data down to the
    first indexed list is nested as before and that list is the current one (the field
    ``parts[0]`` of ``obj`` as ``yaml_dump_typed`` writes it, tags included) with the value set
    inside it.
    """
    schema = (_fields(type(obj)) or {}).get(parts[0])
    if schema is not None and any(part.isdigit() for part in parts):
        field_value = getattr(obj, parts[0])
        if field_value is None:
            if len(parts) > 1 and parts[1].isdigit():
                raise InputError(f"{where}: {parts[0]}: expected a list to index, got null")
            return _nested(parts, value)
        current = yaml_load_data(yaml_dump_typed(field_value, schema=schema,
                                                 child_name=parts[0]))
        for k, part in enumerate(parts):
            if isinstance(current, list) and part.isdigit():
                _set_in(current, parts[k:], value, where, ".".join(parts[:k]))
                return _nested(parts[:k], current)
            current = current.get(part) if isinstance(current, dict) else None
    return _nested(parts, value)


def _nested(parts: list[str], value):
    for part in reversed(parts):
        value = {part: value}
    return value


def _set_in(container: list, parts: list[str], value, where: str, path: str) -> None:
    """Sets ``container[parts[0]][parts[1]]... = value`` in plain YAML data: integer parts
    index lists, other parts are mapping keys, added where missing (the schema check then
    names a wrong one)."""
    for k, part in enumerate(parts):
        if isinstance(container, list):
            if not part.isdigit():
                raise InputError(f"{where}: {path}: expected a list index, got {part!r}")
            index = int(part)
            if index >= len(container):
                raise InputError(
                    f"{where}: {path}: index {index} is out of range (the list has "
                    f"{len(container)} item{'' if len(container) == 1 else 's'})"
                )
            child = container[index]
        else:
            index = part
            child = container.get(part)
        if k == len(parts) - 1:
            container[index] = value
            return
        if not isinstance(child, (dict, list)):
            child = container[index] = {}
        container = child
        path = _key(path, index)
