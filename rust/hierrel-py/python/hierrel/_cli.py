"""The ``hierrel`` console script of the wheel: replaces this process with the engine.

The wheel built by ``scripts/build_wheel.sh`` carries the engine at
``hierrel/bin/hierrel`` (linked to the ``torch`` wheel's libtorch by the relative
rpath ``$ORIGIN/../../torch/lib``); :func:`main` ``exec``s it with the command
line's arguments, so exit status, signals and standard streams are the engine's.

A development install (``make py-install``: ``maturin develop``) has no bundled
engine; there the ``target/release/hierrel`` of the source tree above this file
runs instead. Nothing else is looked up (not ``PATH``: that is this script).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Optional, Sequence

from .engine import bundled_binary, tree_binary


def engine_binary() -> Optional[Path]:
    """The bundled engine, else a source tree's ``target/release/hierrel``; None if
    neither (the lookups are :mod:`hierrel.engine`'s, the one binary finder)."""
    p = bundled_binary()
    if p.is_file() and os.access(p, os.X_OK):
        return p
    return tree_binary()


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    exe = engine_binary()
    if exe is None:
        sys.stderr.write(
            f"hierrel: the engine binary is missing: {bundled_binary()} is not an executable file.\n"
            "This hierrel package was installed without its engine. Install the hierrel wheel "
            "built by scripts/build_wheel.sh (make wheel), or build the engine from source "
            "(make build) and run target/release/hierrel.\n"
        )
        return 127
    try:
        os.execv(exe, [str(exe), *args])
    except OSError as e:  # e.g. a binary for another machine
        sys.stderr.write(f"hierrel: cannot run the engine {exe}: {e}\n")
        return 126
    return 0  # not reached: execv does not return


if __name__ == "__main__":
    sys.exit(main())
