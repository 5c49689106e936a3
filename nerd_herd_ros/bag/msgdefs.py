"""Message definitions for MCAP schemas (``ros2msg``), found in the installed interface files.

rosbag2 stores, per message type, the type's ``.msg`` text followed by every
dependency's text, each introduced by a delimiter line of 80 ``=`` and a
``MSG: pkg/Type`` line; dependencies are visited depth first, in sorted order,
each once, with the names as they are written in the ``.msg`` files (same
package types get their package prefixed).  This module builds the same text.

The ``.msg`` files live in ``<prefix>/share/<pkg>/msg/`` for every ROS install
layout: ``/opt/ros/jazzy`` (apt), a colcon ``install/`` tree, or a virtualenv
with the PyPI wheels (``<venv>/share``).  Prefixes are searched in the order of
``AMENT_PREFIX_PATH``, then the prefix the package's Python module is installed
under, then ``sys.prefix``.  Nothing here imports ROS.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import os
import re
import sys
from pathlib import Path

DELIMITER = "=" * 80 + "\n"

#: Builtin field types of the .msg language (rosbag2's list, plus wstring).
PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
    "int64", "uint64", "string", "wstring",
})

_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_TYPE = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")


class DefinitionNotFound(LookupError):
    """No interface file for a type in any searched prefix."""


def split_type(type_name: str) -> tuple[str, str, str]:
    """``"pkg/msg/Type"`` or ``"pkg/Type"`` -> ``(pkg, "msg", Type)``."""
    m = _TYPE.match(type_name)
    if not m:
        raise ValueError(f"not a ROS interface type name: {type_name!r}")
    return m.group(1), m.group(2) or "msg", m.group(3)


def normalise_type(type_name: str) -> str:
    """``"pkg/Type"`` -> ``"pkg/msg/Type"`` (the form rosbag2 stores as a topic's type)."""
    pkg, ns, name = split_type(type_name)
    return f"{pkg}/{ns}/{name}"


def _module_prefix(pkg: str) -> Path | None:
    """The install prefix of Python package ``pkg`` (``<prefix>/lib/pythonX.Y/site-packages/pkg``)."""
    try:
        spec = importlib.util.find_spec(pkg)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    for loc in spec.submodule_search_locations:
        p = Path(loc).resolve()
        # <prefix>/lib/python3.x/site-packages/<pkg> or <prefix>/local/lib/python3.x/dist-packages/<pkg>
        for up in (p.parents[2:5] if len(p.parents) > 4 else ()):
            if (up / "share" / pkg).is_dir():
                return up
    return None


def prefixes(pkg: str) -> list[Path]:
    """Install prefixes to search for ``share/<pkg>``, most specific first, without duplicates."""
    out: list[Path] = []
    for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if entry:
            out.append(Path(entry))
    mod = _module_prefix(pkg)
    if mod is not None:
        out.append(mod)
    out.append(Path(sys.prefix))
    seen: set[Path] = set()
    uniq = []
    for p in out:
        if p not in seen:
            seen.add(p)
            uniq.append(p)
    return uniq


@functools.cache
def interface_file(type_name: str, ext: str = ".msg") -> Path | None:
    """Path of the installed ``.msg`` (or ``.idl``, ``.json``) file of ``type_name``, or None."""
    pkg, ns, name = split_type(type_name)
    for prefix in prefixes(pkg):
        f = prefix / "share" / pkg / ns / (name + ext)
        if f.is_file():
            return f
    return None


def msg_dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of a ``.msg`` text, sorted, as rosbag2 finds them.

    Constants (``uint8 FOO=1``) have primitive types and drop out; unqualified
    names are types of the same package.
    """
    deps: set[str] = set()
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        ftype = line.split(None, 1)[0]
        ftype = ftype.split("[", 1)[0]
        base = re.split(r"<=", ftype, maxsplit=1)[0]
        if base in PRIMITIVES or not re.fullmatch(r"[A-Za-z0-9_/]+", base):
            continue
        deps.add(base if "/" in base else f"{package}/{base}")
    return sorted(deps)


@functools.cache
def _msg_text(type_name: str) -> str:
    f = interface_file(type_name, ".msg")
    if f is None:
        raise DefinitionNotFound(type_name)
    return f.read_text(encoding="utf-8")


def message_definition(type_name: str) -> str:
    """The full ``ros2msg`` schema text of ``type_name`` with its dependencies, as rosbag2 writes it.

    Raises :class:`DefinitionNotFound` if the ``.msg`` file of the type or of a
    dependency is not installed.
    """
    seen: set[str] = set()

    def recurse(name: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(f"message definition of {type_name} nests too deeply")
        text = _msg_text(name)
        result = text
        for dep in msg_dependencies(text, split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                result += "\n" + DELIMITER + f"MSG: {dep}\n" + recurse(dep, depth - 1)
        return result

    return recurse(type_name, 50)


@functools.cache
def type_description_hash(type_name: str) -> str:
    """The ``RIHS01_...`` type hash from the installed ``.json`` type description, or ``""``."""
    f = interface_file(type_name, ".json")
    if f is None:
        return ""
    try:
        data = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return ""
    want = normalise_type(type_name)
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == want:
            return str(entry.get("hash_string", ""))
    return ""
