"""numba's disk cache kept honest across modules.

numba keys a cached function by the time stamp of its own file, so a cached caller, which
holds its callees' machine code, survives an edit of a callee in another file (a
documented limit of numba's cache). :func:`invalidate_on_edits` hashes the sources of every
function a group of kernels compiles; when the hash differs from the one stored, the given
files get a new time stamp, which invalidates their cached kernels.
"""

from __future__ import annotations

import hashlib
import inspect
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any


def invalidate_on_edits(
    functions: Iterable[Callable[..., Any]], stamp: Path, touch: Iterable[str]
) -> None:
    """Renew the time stamps of the files ``touch`` when the sources of ``functions`` differ
    from the hash stored at ``stamp`` (then store the new hash). Nothing happens where the
    package is read-only (an installed, unedited copy)."""
    digest = hashlib.sha256("".join(inspect.getsource(f) for f in functions).encode()).hexdigest()
    try:
        if stamp.read_text(encoding="ascii") == digest:
            return
    except OSError:
        pass
    try:
        for path in touch:
            os.utime(path)
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest, encoding="ascii")
    except OSError:
        pass
