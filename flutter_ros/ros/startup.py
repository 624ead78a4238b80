"""Start-up checks of the sim node's command line: parameter files and ``-p`` overrides.

ROS 2 itself ignores a parameter the node does not declare and a parameter-file section for another node,
and rcl reports a bad file with a multi-line traceback. The node decides instead (docs/node.md, "Start-up
errors"):

- a missing, unreadable, malformed or empty parameter file, or one that is not ``node: {ros__parameters:
  {...}}``: exit 2 and one line naming the file and the problem (checked before rcl reads it);
- a parameter this node does not declare, given with ``-p`` or in a section naming this node: exit 2 and
  one line listing them (a typo would otherwise run silently on the default);
- a file none of whose sections applies to this node, and unknown names in a wildcard (``/**``) section,
  which other nodes share by design: one warning listing what was ignored.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from flutter_ros.model.config import ConfigError

__all__ = ["RosArguments", "parse_ros_arguments", "unknown_parameters"]

_PARAMS_KEY = "ros__parameters"


@dataclass
class RosArguments:
    """What the command line gives the node: parameter files (checked) and ``-p`` names."""

    files: list[Path] = field(default_factory=list)
    sections: dict[Path, dict[str, list[str]]] = field(default_factory=dict)  #: file → section → names
    overrides: list[str] = field(default_factory=list)  #: names given with -p/--param


def _flat_names(params: Mapping[str, Any], prefix: str = "") -> list[str]:
    names: list[str] = []
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            names += _flat_names(value, f"{name}.")
        else:
            names.append(name)
    return names


def _read_params_file(path: Path) -> dict[str, list[str]]:
    """Section → flat parameter names; :class:`ConfigError` with one line for a file that rcl would refuse."""
    try:
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"parameter file {path}: {err.strerror or err}") from None
    try:
        loaded = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ConfigError(f"parameter file {path} is not valid YAML{where}: {problem}") from None
    if loaded is None:
        raise ConfigError(f"parameter file {path} is empty")
    if not isinstance(loaded, Mapping):
        raise ConfigError(f"parameter file {path} must map node names to {{{_PARAMS_KEY}: ...}}, "
                          f"not a {type(loaded).__name__}")
    sections: dict[str, list[str]] = {}
    _collect_sections(path, "", loaded, sections)
    return sections


def _collect_sections(path: Path, prefix: str, body: Mapping[str, Any], sections: dict[str, list[str]]) -> None:
    """Node sections, also nested under namespaces (``ns: {node: {ros__parameters: ...}}``)."""
    for key, value in body.items():
        name = f"{prefix}/{str(key).strip('/')}" if prefix else str(key)
        if not isinstance(value, Mapping):
            raise ConfigError(f"parameter file {path}: section {name!r} must hold {_PARAMS_KEY}, "
                              f"not {str(value)[:40]!r}")
        if _PARAMS_KEY in value:
            params = value[_PARAMS_KEY]
            if not isinstance(params, Mapping):
                raise ConfigError(f"parameter file {path}: {name}.{_PARAMS_KEY} must be a mapping")
            sections[name] = _flat_names(params)
        else:
            _collect_sections(path, name, value, sections)


def parse_ros_arguments(argv: Sequence[str]) -> RosArguments:
    """The parameter files and ``-p`` names after ``--ros-args``; raises :class:`ConfigError` for a bad file."""
    result = RosArguments()
    in_ros = False
    args = list(argv)
    i = 0
    while i < len(args):
        arg = args[i]
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--":
            in_ros = False
        elif in_ros and arg == "--params-file" and i + 1 < len(args):
            path = Path(args[i + 1])
            result.files.append(path)
            result.sections[path] = _read_params_file(path)
            i += 1
        elif in_ros and arg in ("-p", "--param") and i + 1 < len(args):
            name, sep, _value = args[i + 1].partition(":=")
            if sep:
                result.overrides.append(name.rsplit(":", 1)[-1])  # node:name applies to that node only
            i += 1
        i += 1
    return result


def _pattern(section: str) -> re.Pattern[str]:
    """rcl's node-name wildcards: ``/**`` any number of tokens, ``/*`` one token."""
    key = section if section.startswith("/") else "/" + section
    out = ""
    for token in re.split(r"(/\*\*|/\*)", key):
        if token == "/**":
            out += r"(/[^/]+)*"
        elif token == "/*":
            out += r"/[^/]+"
        else:
            out += re.escape(token)
    return re.compile(out + r"\Z")


def _applies(section: str, node_fqn: str) -> bool:
    return bool(_pattern(section).match(node_fqn))


def unknown_parameters(args: RosArguments, node_fqn: str, declared: set[str]) -> tuple[list[str], list[str]]:
    """``(errors, ignored)``: undeclared names addressed to this node, and what it ignores (other nodes'
    sections; unknown names in wildcard sections), each as ``name (origin)`` text.

    ``args`` is what the command line gave (parameter files and ``-p`` names), ``node_fqn`` the node's
    fully qualified name (which sections apply), ``declared`` the names the node declared.
    """
    errors: list[str] = []
    ignored: list[str] = []
    node_name = node_fqn.rsplit("/", 1)[-1]
    for path, sections in args.sections.items():
        applied = False
        for section, names in sections.items():
            if not _applies(section, node_fqn):
                ignored.append(f"section {section!r} of {path} (not this node: {node_fqn})")
                continue
            applied = True
            wildcard = node_name not in section
            unknown = [n for n in names if n not in declared]
            if unknown and wildcard:
                ignored.append(f"{', '.join(unknown[:8])} in section {section!r} of {path} (not parameters of "
                               f"{node_fqn})")
            elif unknown:
                errors.append(f"{', '.join(unknown[:8])}{' ...' if len(unknown) > 8 else ''} "
                              f"(section {section!r} of {path})")
        if not applied and not sections:
            ignored.append(f"{path}: no sections")
    unknown_overrides = [n for n in args.overrides if n not in declared]
    if unknown_overrides:
        errors.append(f"{', '.join(unknown_overrides[:8])} (-p)")
    return errors, ignored
