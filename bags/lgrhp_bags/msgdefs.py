"""Message definitions in rosbag2's ``ros2msg`` schema encoding.

rosbag2 stores, for each topic type, the type's .msg text followed by the text of every
type it depends on, each preceded by a separator line of 80 '=' and ``MSG: pkg/Name``.
We read the .msg files from the ament index (``share/<pkg>/msg/<Name>.msg``).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

SEPARATOR = "=" * 80

BUILTIN_TYPES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
}


class UnknownMessageTypeError(LookupError):
    """A message type whose definition or Python module cannot be found."""


def normalize_type(type_name: str) -> str:
    """'pkg/msg/Name' or 'pkg/Name' -> 'pkg/msg/Name'."""
    parts = type_name.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and parts[1] == "msg":
        return type_name
    raise UnknownMessageTypeError(f"not a message type name: {type_name!r}")


def _prefixes() -> list[Path]:
    paths = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if Path(sys.prefix) not in paths:
        paths.append(Path(sys.prefix))
    return paths


def msg_file(type_name: str) -> Path:
    pkg, _, name = normalize_type(type_name).split("/")
    for prefix in _prefixes():
        path = prefix / "share" / pkg / "msg" / f"{name}.msg"
        if path.exists():
            return path
    raise UnknownMessageTypeError(f"no definition of {type_name} on the ament index ({pkg}/msg/{name}.msg)")


def _field_types(text: str, pkg: str) -> list[str]:
    """The non-builtin field types of a .msg text, as 'pkg/msg/Name'."""
    deps = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) < 2 or "=" in tokens[1] or (len(tokens) > 2 and tokens[2].startswith("=")):
            continue  # a constant
        ftype = tokens[0].split("[", 1)[0].split("<=", 1)[0]
        if ftype in BUILTIN_TYPES:
            continue
        if ftype == "Header":
            ftype = "std_msgs/Header"
        deps.append(normalize_type(ftype if "/" in ftype else f"{pkg}/{ftype}"))
    return deps


def full_definition(type_name: str) -> str:
    """The concatenated definition of ``type_name`` and all its dependencies."""
    root = normalize_type(type_name)
    order, seen, queue = [], {root}, [root]
    texts: dict[str, str] = {}
    while queue:
        t = queue.pop(0)
        texts[t] = msg_file(t).read_text()
        order.append(t)
        for dep in _field_types(texts[t], t.split("/")[0]):
            if dep not in seen:
                seen.add(dep)
                queue.append(dep)
    parts = [texts[root].rstrip("\n")]
    for t in order[1:]:
        pkg, _, name = t.split("/")
        parts.append(f"{SEPARATOR}\nMSG: {pkg}/{name}\n{texts[t].rstrip(chr(10))}")
    return "\n".join(parts) + "\n"


def message_class(type_name: str):
    """The rosidl Python class of 'pkg/msg/Name'."""
    import importlib

    pkg, _, name = normalize_type(type_name).split("/")
    try:
        module = importlib.import_module(f"{pkg}.msg")
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise UnknownMessageTypeError(f"no Python message class for {type_name}: {exc}") from None
