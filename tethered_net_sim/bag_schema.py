"""What a rosbag2-compatible MCAP needs besides the bytes: message definitions and QoS text.

A schema is the installed ``.msg`` text of the type followed, for every type it uses (once
each, in order of first use), by a line of 80 ``=``, a line ``MSG: pkg/Type`` and that
type's ``.msg`` text: rosbag2's layout (NOTES.md section 5), which Foxglove and `rosbags`
read. The ``.msg`` files are found under ``share/<pkg>/msg/`` of every prefix in
``AMENT_PREFIX_PATH`` and of this Python environment (where the PyPI wheels put them).
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import yaml

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
              "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring"}
SEPARATOR = "=" * 80


class SchemaError(LookupError):
    """A message type whose definition is not installed."""


def _prefixes() -> list[Path]:
    out = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    out.append(Path(sys.prefix))
    return out


def msg_file(type_name: str) -> Path:
    """``pkg/msg/Type`` or ``pkg/Type`` -> the installed ``Type.msg``."""
    pkg, _, name = _split(type_name)
    for prefix in _prefixes():
        path = prefix / "share" / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            return path
    raise SchemaError(f"no {pkg}/msg/{name}.msg under {', '.join(map(str, _prefixes()))}")


def _split(type_name: str) -> tuple[str, str, str]:
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], "msg", parts[2]
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    raise SchemaError(f"not a message type name: {type_name!r}")


_FIELD = re.compile(r"^\s*([A-Za-z_][\w/]*)(?:<=\d+)?(?:\[[^\]]*\])?\s+\w+")


def _dependencies(pkg: str, text: str) -> list[str]:
    """The message types a ``.msg`` text uses, as ``pkg/Type``, in order."""
    deps = []
    for line in text.splitlines():
        line = line.split("#", 1)[0]
        m = _FIELD.match(line)
        if not m:
            continue
        kind = m.group(1)
        if kind in PRIMITIVES:
            continue
        if re.match(r"^\s*\w+\s+\w+\s*=", line):       # a constant
            continue
        if "/" not in kind:
            kind = "std_msgs/Header" if kind == "Header" else f"{pkg}/{kind}"
        kind = kind.replace("/msg/", "/")
        if kind not in deps:
            deps.append(kind)
    return deps


def message_definition(type_name: str) -> str:
    """The rosbag2 ``ros2msg`` schema text of a type (``sensor_msgs/msg/JointState``)."""
    pkg, _, name = _split(type_name)
    top = msg_file(type_name).read_text()
    parts = [top]
    seen = {f"{pkg}/{name}"}
    queue = _dependencies(pkg, top)
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        text = msg_file(dep).read_text()
        parts.append(f"{SEPARATOR}\nMSG: {dep}\n{text}")
        queue.extend(d for d in _dependencies(dep.split("/")[0], text) if d not in seen)
    return "\n".join(p.rstrip("\n") for p in parts) + "\n"


def _wire_fields(text: str) -> dict[str, list[tuple[str, str]]]:
    """Each section of a ``ros2msg`` schema ("" for the top-level type) as its fields'
    (type, name) pairs: what decides the CDR layout. Comments, defaults and constants do
    not; nor does how a writer spells a type's package (``Header``, ``std_msgs/Header``)."""
    sections: dict[str, list[tuple[str, str]]] = {}
    name, fields = "", []
    for line in text.splitlines():
        if line.strip() == SEPARATOR:
            sections[name], name, fields = fields, "", []
            continue
        if line.startswith("MSG: "):
            name = line[5:].strip().replace("/msg/", "/").rsplit("/", 1)[-1]
            continue
        words = line.split("#", 1)[0].split()
        if len(words) < 2 or "=" in words[1] or (len(words) > 2 and words[2] == "="):
            continue                        # blank, comment-only or a constant
        fields.append((re.sub(r"^.*/", "", words[0]), words[1]))
    sections[name] = fields
    return {k: v for k, v in sections.items() if v or k == ""}


def schema_difference(type_name: str, recorded_text: str) -> str | None:
    """Why a recorded schema does not describe the installed type's CDR layout, or None if
    it does; `SchemaError` if the type is not installed."""
    installed = _wire_fields(message_definition(type_name))
    recorded = _wire_fields(recorded_text)
    for section, fields in installed.items():
        if section not in recorded and section:
            continue                        # a writer may leave out a dependency's text
        if recorded.get(section) != fields:
            where = f"MSG: {section}" if section else "its top-level fields"
            return (f"the recorded definition of {type_name} differs from the installed one "
                    f"in {where}")
    return None


# ----------------------------------------------------------------------------- QoS
_INFINITE = {"sec": 9223372036, "nsec": 854775807}     # RMW_DURATION_INFINITE


def _duration(d) -> dict:
    ns = d.nanoseconds
    if ns == 0 or ns >= 9223372036854775807:
        return dict(_INFINITE) if ns else {"sec": 0, "nsec": 0}
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_profiles_yaml(profiles) -> str:
    """``offered_qos_profiles`` of a channel, as rosbag2 (Jazzy, metadata version 9) writes
    it: a YAML list, one entry per publisher, policies by name."""
    def name(policy) -> str:
        return policy.name.lower()

    out = []
    for p in profiles:
        out.append({
            "history": name(p.history),
            "depth": int(p.depth),
            "reliability": name(p.reliability),
            "durability": name(p.durability),
            "deadline": _duration(p.deadline),
            "lifespan": _duration(p.lifespan),
            "liveliness": name(p.liveliness),
            "liveliness_lease_duration": _duration(p.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(p.avoid_ros_namespace_conventions),
        })
    return yaml.safe_dump(out, sort_keys=False)
