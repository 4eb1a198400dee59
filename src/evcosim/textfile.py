"""Reading the text input files (scenarios, connection files, model files, cycles).

Every input file is UTF-8 (a leading byte-order mark is allowed). :func:`read_text`
turns a file that cannot be read or decoded into one :class:`ConfigError` naming
the file, the line and the offending byte, never a ``UnicodeDecodeError``.
"""

from __future__ import annotations

from pathlib import Path

from .errors import ConfigError

BOM = "\ufeff"


def decode(data: bytes, source: str) -> str:
    """``data`` decoded as UTF-8 (without a leading BOM), or a ConfigError placed at
    the line and column of the first byte that is not UTF-8."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        head = data[:exc.start]
        line = head.count(b"\n") + 1
        column = exc.start - (head.rfind(b"\n") + 1) + 1
        binary = b"\x00" in data[:4096]
        raise ConfigError(f"{'a binary file, ' if binary else ''}not UTF-8 text: byte "
                          f"0x{data[exc.start]:02x} at column {column} (byte offset {exc.start})",
                          source=source, line=line, allowed="UTF-8 text") from None
    return text[1:] if text.startswith(BOM) else text


def read_text(path, source: str | None = None) -> str:
    """The text of the file ``path`` (UTF-8); ``source`` names it in messages
    (default: the path)."""
    path = Path(path)
    src = source or str(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read the file: {exc.strerror or exc}", source=src) from None
    return decode(data, src)


def parse_toml(text: str, source: str) -> dict:
    """``text`` parsed as TOML, or one ConfigError naming ``source`` and the line."""
    import re
    import tomllib
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise ConfigError(f"not valid TOML: {exc}", source=source, line=int(m.group(1)) if m else None) from None
