"""Keep numba's on-disk cache of the Overcooked rules consistent with their sources.

numba's ``cache=True`` checks only the source file of the function it caches, not the files of
the functions it calls or inlines: after editing ``dynamics.py`` the cached ``kernel`` would
silently keep the old rules. :func:`drop_stale_cache` hashes every rule module and, when the
hash changed, deletes this package's cached numba code, which is then recompiled once.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
RULE_MODULES = ("arrays.py", "belief.py", "controller.py", "dynamics.py", "kernel.py", "layouts.py", "planner.py")


def sources_hash() -> str:
    digest = hashlib.sha1()
    for name in RULE_MODULES:
        digest.update((PACKAGE_DIR / name).read_bytes())
    return digest.hexdigest()


def drop_stale_cache() -> None:
    """Delete cached compiled code in ``__pycache__`` if any rule module changed since it was made."""
    cache_dir = PACKAGE_DIR / "__pycache__"
    stamp = cache_dir / "overcooked-rules.sha1"
    current = sources_hash()
    try:
        if stamp.read_text() == current:
            return
    except OSError:
        pass
    try:
        cache_dir.mkdir(exist_ok=True)
        for path in list(cache_dir.glob("*.nbi")) + list(cache_dir.glob("*.nbc")):
            path.unlink(missing_ok=True)
        stamp.write_text(current)
    except OSError:  # a read-only install: numba then caches elsewhere or not at all
        pass
