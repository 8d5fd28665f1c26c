"""Strict reading of the project's YAML files and strict JSON Schema validation: a key written
twice, an integral float where an integer is meant, a NaN or inf, an enum value of another type
are errors naming the file or the key (plain PyYAML and JSON Schema accept each silently)."""
from __future__ import annotations

import math
from pathlib import Path

import yaml

from obe.errors import ConfigError


class _StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a key written twice in one mapping (PyYAML, like
    Snakemake's loader, silently keeps the last one)."""


def _mapping_without_duplicates(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":  # `<<: *anchor`: explicit keys override
            continue
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise ConfigError(f"line {key_node.start_mark.line + 1}: key {key!r} is written "
                              f"twice in one mapping (first on line {seen[key]}); the last "
                              "would silently win")
        seen[key] = key_node.start_mark.line + 1
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                              _mapping_without_duplicates)


def read_yaml(path: str | Path):
    """The YAML document at ``path``: duplicate keys, unreadable files and YAML syntax errors are
    one :class:`ConfigError` line naming the file (every YAML file the project reads goes here)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"{path}: cannot be read ({err.strerror or err})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a YAML file (not UTF-8 text)") from None
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (a SafeLoader subclass)
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ConfigError(f"{path}: not valid YAML{where}: {problem}") from None


def check_yaml_files(paths) -> None:
    """Read each config file strictly (:func:`read_yaml`): the Snakefile calls this on
    Snakemake's ``workflow.configfiles``, which Snakemake itself parsed letting a duplicated key
    silently win."""
    for path in paths:
        read_yaml(path)


def _same(a, b) -> bool:
    """Equal and of the same JSON type: 2.0 is not the enum value 2, True is not 1."""
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return type(a) is type(b) and a == b
    return a == b


def strict_validator(schema: dict):
    """A draft 2020-12 validator of ``schema`` in which an integer is an ``int`` (10.0 is not
    one), a number is finite (NaN passes every comparison of plain JSON Schema, inf every
    lower bound), and ``enum``/``const`` compare types too."""
    from jsonschema import Draft202012Validator, ValidationError, validators

    def is_integer(_, x):
        return isinstance(x, int) and not isinstance(x, bool)

    def is_number(_, x):
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

    def enum(_, allowed, instance, __):
        if not any(_same(instance, a) for a in allowed):
            yield ValidationError(f"{instance!r} is not one of {allowed!r}")

    def const(_, allowed, instance, __):
        if not _same(instance, allowed):
            yield ValidationError(f"{allowed!r} was expected")

    checker = Draft202012Validator.TYPE_CHECKER.redefine_many(
        {"integer": is_integer, "number": is_number})
    cls = validators.extend(Draft202012Validator, validators={"enum": enum, "const": const},
                            type_checker=checker)
    return cls(schema)


def _as_list(value) -> list:
    return value if isinstance(value, list) else [value]
