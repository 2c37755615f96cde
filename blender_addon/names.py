"""File names of rooms: ``file_stem`` turns a room id into a file name stem that stays
inside its folder on every system. It is the rule of the engine
(``hierrel_scene::io::file_stem``; ``hierrel.file_stem`` in the Python package), so
``<stem>.glb`` from ``hierrel export --all`` and ``<stem>.png`` from ``hierrel render``
are found under the names this add-on and ``render_farm.py`` look for; a test holds
the two equal. No bpy here: ``render_farm.py`` loads this file from beside itself."""

from __future__ import annotations

MAX_STEM = 160
_KEPT = frozenset(b"abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_")
_DEVICES = {"CON", "PRN", "AUX", "NUL"}


def _fnv1a64(data: bytes) -> int:
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def file_stem(room_id: str) -> str:
    """ASCII letters, digits, ``-`` and ``_`` kept; every other UTF-8 byte written
    ``%XX``; an empty id is ``%``; a Windows device name (``CON``, ``COM1``, ...) has
    its first letter encoded; past ``MAX_STEM`` characters, the start, ``~`` and the
    id's 64-bit FNV-1a hash. Different ids give different stems."""
    if room_id == "":
        return "%"
    raw = room_id.encode("utf-8")
    out = "".join(chr(b) if b in _KEPT else f"%{b:02X}" for b in raw)
    up = out.upper()
    if up in _DEVICES or (len(up) == 4 and up[:3] in ("COM", "LPT") and up[3].isdigit()):
        out = f"%{ord(out[0]):02X}{out[1:]}"
    if len(out) > MAX_STEM:
        cut = MAX_STEM - 17
        while out[cut - 1] == "%" or (cut >= 2 and out[cut - 2] == "%"):
            cut -= 1
        out = f"{out[:cut]}~{_fnv1a64(raw):016x}"
    return out
