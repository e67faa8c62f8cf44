"""Our interfaces as rosbag2 stores them: the ``ros2msg`` definition text and the
REP-2011 type hash of a message or service type, read from the installed interface
package (``AMENT_PREFIX_PATH``), and the spellings of type names.

Used by every MCAP writer and reader of the project: the node's timing log, the
replay's log and the bags (``cov_accel_node.bags``). Two forms of a definition:

* ``rosbag2_definition``: the schema text rosbag2 Jazzy records (its
  ``LocalMessageDefinitionSource``), what every writer of the project stores: the
  installed .msg file as it is, then each dependency (sorted, each once, depth first)
  after a blank line, a line of 80 ``=`` and ``MSG: <the name as the field spells it>``;
  a service-event topic gets the service: ``SRV: pkg/srv/Name``, the .srv text, then its
  dependencies the same way;
* ``ros2msg_definition``: the message form of any type, ``_Event``, ``_Request`` and
  ``_Response`` of a service included (the type's fields with complex types written
  ``pkg/T``, then each dependency after ``====`` and ``MSG: pkg/T``): what the bag
  reader compares a stored schema with, field by field, and what ``rosbags`` parses for
  a service event (it cannot parse the ``SRV:`` form).
"""

from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path

SEPARATOR = "=" * 80
PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring"})


def _share_dirs() -> list[Path]:
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return [Path(p) / "share" for p in prefixes]


def _interface_file(package: str, kind: str, name: str, ext: str) -> Path:
    for share in _share_dirs():
        path = share / package / kind / f"{name}.{ext}"
        if path.is_file():
            return path
    raise FileNotFoundError(f"{package}/{kind}/{name}.{ext} is not installed under "
                            f"AMENT_PREFIX_PATH (source scripts/env.sh)")


def split_type(type_name: str) -> tuple[str, str, str]:
    """'pkg/msg/T', 'pkg/T', 'pkg/srv/T_Request', 'pkg/srv/msg/T' -> (pkg, kind, T)."""
    parts = type_name.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    if len(parts) == 4 and parts[1] == "srv" and parts[2] == "msg":  # rosbags' naming
        return parts[0], "srv", parts[3]
    raise ValueError(f"not an interface type name: {type_name!r}")


def normalize_type(type_name: str) -> str:
    """The canonical 'pkg/kind/T' form of a type name."""
    pkg, kind, name = split_type(type_name)
    return f"{pkg}/{kind}/{name}"


def _message_text(type_name: str) -> str:
    """The .msg text of a message type; for pkg/srv/X_Request|_Response the part of X.srv."""
    pkg, kind, name = split_type(type_name)
    if kind == "msg":
        return _interface_file(pkg, "msg", name, "msg").read_text()
    if kind == "srv":
        for suffix, part in (("_Request", 0), ("_Response", 1)):
            if name.endswith(suffix):
                srv = _interface_file(pkg, "srv", name[: -len(suffix)], "srv").read_text()
                return re.split(r"^---\s*$", srv, flags=re.MULTILINE)[part].strip("\n") + "\n"
        if name.endswith("_Event"):
            base = name[: -len("_Event")]
            return (f"service_msgs/ServiceEventInfo info\n"
                    f"{pkg}/{base}_Request[<=1] request\n"
                    f"{pkg}/{base}_Response[<=1] response\n")
    raise ValueError(f"no definition for {type_name!r}")


def field_lines(text: str) -> list[tuple[str, str]]:
    """(type, name) of each field of a .msg text; constants and comments dropped."""
    fields = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        words = line.split()
        if len(words) < 2 or "=" in words[1] or (len(words) > 2 and words[2].startswith("=")):
            continue  # a constant (type NAME=value or type NAME = value)
        fields.append((words[0], words[1]))
    return fields


def _resolve(package: str, name: str) -> str:
    """'pkg/kind/T' of a type named pkg/T in a field: a message, or the request or response
    part of a service when the package has no such message but has the .srv."""
    for suffix in ("_Request", "_Response", "_Event"):
        if name.endswith(suffix):
            try:
                _interface_file(package, "msg", name, "msg")
            except FileNotFoundError:
                return f"{package}/srv/{name}"
    return f"{package}/msg/{name}"


def base_type(field_type: str, package: str) -> str | None:
    """The complex type a field refers to, as 'pkg/kind/T', or None for a primitive."""
    base = re.sub(r"\[.*\]$", "", field_type)
    base = re.sub(r"<=\d+$", "", base)
    if base in PRIMITIVES:
        return None
    if base == "Header":
        return "std_msgs/msg/Header"
    if "/" in base:
        pkg, kind, name = split_type(base)
        return _resolve(pkg, name) if base.count("/") == 1 else f"{pkg}/{kind}/{name}"
    # a bare name in a .srv file means a message of the same package
    return f"{package}/msg/{base}"


def short_name(type_name: str) -> str:
    """'pkg/T' of a type name (the form field types take in .msg files)."""
    pkg, _, name = split_type(type_name)
    return f"{pkg}/{name}"


def _qualified(text: str, package: str) -> str:
    """``text`` with every complex field type written as ``pkg/T``: bare names (a type
    used inside a .srv, or ``Header``) get their package; ``pkg/msg/T`` loses ``msg``."""
    out = []
    for line in text.splitlines():
        stripped = line.split("#", 1)[0].strip()
        words = stripped.split()
        if len(words) >= 2 and "=" not in stripped:
            base = re.sub(r"(\[.*\])$", "", words[0])
            suffix = words[0][len(base):]
            if base not in PRIMITIVES and not base.startswith(("string<=", "wstring<=")):
                if base == "Header":
                    full = "std_msgs/Header"
                elif "/" in base:
                    full = short_name(base)
                else:
                    full = f"{package}/{base}"
                line = line.replace(words[0], full + suffix, 1)
        out.append(line)
    return "\n".join(out).rstrip("\n") + "\n"


def ros2msg_definition(type_name: str) -> str:
    """The complete ``ros2msg`` definition of a type: its fields, then each dependency once
    (depth first) after ``====...`` and ``MSG: pkg/T`` lines."""
    root = normalize_type(type_name)
    seen = {root}
    parts = []

    def visit(name: str, header: bool) -> None:
        pkg, kind, _ = split_type(name)
        text = _message_text(name)
        if header:
            # pkg/T, as rosbag2's message-definition cache writes it and as field types
            # are spelled: mcap_ros2 resolves field types by pkg/T, and rosbags reads
            # both as pkg/msg/T, so each side finds every block
            parts.append(f"{SEPARATOR}\nMSG: {short_name(name)}\n")
        parts.append(_qualified(text, pkg))
        for field_type, _ in field_lines(text):
            dep = base_type(field_type, pkg)
            if dep is not None and dep not in seen:
                seen.add(dep)
                visit(dep, True)

    visit(root, False)
    return "".join(parts)


def type_hash(type_name: str) -> str:
    """The RIHS01 type hash of a type from the interface package's .json, or ''."""
    pkg, kind, name = split_type(type_name)
    base = re.sub(r"_(Request|Response|Event)$", "", name) if kind == "srv" else name
    try:
        path = _interface_file(pkg, kind, base, "json")
    except FileNotFoundError:
        return ""
    full = f"{pkg}/{kind}/{name}"
    for entry in json.loads(path.read_text()).get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry.get("hash_string", ""))
    return ""


# -- rosbag2's schema text -----------------------------------------------------------------
# What rosbag2 Jazzy's LocalMessageDefinitionSource stores as the schema of a channel: the
# interface file as installed, then each dependency after a blank-line-preceded delimiter
# (80 '=', then 'MSG: <name as the field spells it>'), depth first, dependencies of one
# file in sorted order, each once. A service-event channel gets the service: the
# delimiter 'SRV: pkg/srv/Name' first, the .srv text, then its dependencies.

_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_ROSBAG2_NAME = re.compile(r"^([a-zA-Z0-9_]+)/(?:msg/|srv/)?([a-zA-Z0-9_]+)$")
_ROSBAG2_PRIMITIVES = PRIMITIVES - {"wstring"}


def _rosbag2_dependencies(text: str, package: str) -> list[str]:
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _ROSBAG2_PRIMITIVES:
            continue
        found.add(name if "/" in name else f"{package}/{name}")
    return sorted(found)


def _rosbag2_file(name: str, kind: str) -> tuple[str, str]:
    """(text, package) of the installed .msg / .srv rosbag2 reads for a type name."""
    match = _ROSBAG2_NAME.match(name)
    if match is None:
        raise ValueError(f"not a type name rosbag2 understands: {name!r}")
    package, base = match.groups()
    return _interface_file(package, kind, base, kind).read_text(), package


def _rosbag2_delimiter(kind: str, name: str) -> str:
    return f"{SEPARATOR}\n{kind}: {name}\n"


def rosbag2_definition(type_name: str) -> str:
    """The schema text rosbag2 Jazzy records for a topic of ``type_name``: a message type,
    or a service's ``_Event`` type (a service-event topic), whose schema is the service."""
    seen: set[str] = set()

    def append(name: str) -> str:
        text, package = _rosbag2_file(name, "msg")
        out = text
        for dep in _rosbag2_dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + _rosbag2_delimiter("MSG", dep) + append(dep)
        return out

    pkg, kind, name = split_type(type_name)
    if kind != "srv":
        return append(type_name)
    if not name.endswith("_Event"):
        raise ValueError(f"rosbag2 records no topic of type {type_name!r}")
    service = f"{pkg}/srv/{name[: -len('_Event')]}"
    text, package = _rosbag2_file(service, "srv")
    out = _rosbag2_delimiter("SRV", service) + text
    for dep in _rosbag2_dependencies(text, package):
        if dep not in seen:
            seen.add(dep)
            out += "\n" + _rosbag2_delimiter("MSG", dep) + append(dep)
    return out
