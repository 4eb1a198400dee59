"""Where compiled code is cached on disk.

numba's on-disk cache checks only the source file of the function it caches, not
the functions that function calls; a cached assembled right-hand side could then
outlive an edit of a component it inlined. So the cache folder is keyed by a
fingerprint of the whole package source: any edit starts a fresh cache. Set
``EVCOSIM_CACHE_DIR`` to move it, or ``NUMBA_CACHE_DIR`` to take over entirely.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_PKG = Path(__file__).resolve().parent


def fingerprint(pkg: Path = _PKG) -> str:
    """sha1 (12 hex) over the Python sources of the package in folder ``pkg``."""
    h = hashlib.sha1()
    for f in sorted(pkg.rglob("*.py")):
        if "__pycache__" in f.relative_to(pkg).parts:
            continue
        h.update(f.relative_to(pkg).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:12]


FINGERPRINT = fingerprint()


def cache_root() -> Path:
    base = os.environ.get("EVCOSIM_CACHE_DIR")
    if base:
        root = Path(base)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        root = (Path(xdg) if xdg else Path.home() / ".cache") / "evcosim"
    return root / FINGERPRINT


def configure_numba_cache() -> None:
    """Point numba's cache at the fingerprinted folder unless the user chose one.

    Must run before numba is imported (numba reads the variable at import)."""
    if "NUMBA_CACHE_DIR" not in os.environ:
        d = cache_root() / "numba"
        try:
            d.mkdir(parents=True, exist_ok=True)
            os.environ["NUMBA_CACHE_DIR"] = str(d)
        except OSError:
            pass  # read-only home: numba falls back to its own default


def generated_dir() -> Path:
    d = cache_root() / "generated"
    d.mkdir(parents=True, exist_ok=True)
    return d
