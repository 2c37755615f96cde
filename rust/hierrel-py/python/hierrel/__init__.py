"""hierrel: furnished indoor rooms with hierarchical relationship triplets.

The engine is Rust (the `_hierrel` extension); this package re-exports it:

* scenes — :class:`Scene` (numpy views of positions, sizes, yaws, features;
  renders), :func:`load_scenes`, :func:`save_scenes`;
* data — :func:`synthesize` (the procedural stand-in for 3D-FRONT),
  :func:`import_front`, :func:`import_atiss`, :func:`export_atiss`;
* relationships — :func:`extract_triplets` → :class:`Triplets`;
* geometry — :class:`Library` (procedural, folder or 3D-FUTURE), retrieval by
  feature, glTF export;
* models and metrics — :func:`generate` (any trained model, every task) runs in
  the persistent engine ``hierrel serve`` (one per process, :class:`Engine`, see
  :mod:`hierrel.engine`) and :func:`evaluate` (every metric) in a ``hierrel eval``
  process; :func:`geometric_metrics` runs in process. :func:`find_binary` finds
  the executable (``binary()`` is its old name).

Errors from the engine raise :class:`HierrelError` with the engine's message,
which names the file, the room and the field. The module does not load libtorch,
so it imports next to ``bpy`` in either order.
"""

from ._hierrel import (
    HierrelError,
    Library,
    Scene,
    Triplets,
    __version__,
    classes,
    export_atiss,
    extract_triplets,
    file_stem,
    geometric_metrics,
    import_atiss,
    import_front,
    load_scenes,
    save_scenes,
    settle,
    synthesize,
)
from .engine import REQUEST_TIMEOUT, Engine, EngineError, find_binary
from .worker import binary, evaluate, generate

__all__ = [
    "REQUEST_TIMEOUT",
    "Engine",
    "EngineError",
    "HierrelError",
    "Library",
    "binary",
    "evaluate",
    "find_binary",
    "generate",
    "geometric_metrics",
    "settle",
    "Scene",
    "Triplets",
    "__version__",
    "classes",
    "export_atiss",
    "extract_triplets",
    "file_stem",
    "import_atiss",
    "import_front",
    "load_scenes",
    "save_scenes",
    "synthesize",
]
