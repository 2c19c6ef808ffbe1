"""Load the compiled engine: the module named by MIROSOT_ENGINE_MODULE
(default ``engine_c._engine``; the sanitizer build is ``engine_c._engine_asan``)."""

from __future__ import annotations

import importlib
import os
from types import ModuleType

DEFAULT_MODULE = "engine_c._engine"


def module_name() -> str:
    return os.environ.get("MIROSOT_ENGINE_MODULE", DEFAULT_MODULE)


def load() -> ModuleType:
    """The compiled cffi module (``.ffi``, ``.lib``), or a clear ImportError."""
    name = module_name()
    try:
        return importlib.import_module(name)
    except ImportError as err:
        raise ImportError(
            f"the C engine module {name!r} is not built ({err}); build it with "
            "`.venv/bin/python engine_c/build_engine.py` from the repo root "
            "(or `pip install -e .`)"
        ) from err


_module = load()
ffi = _module.ffi
lib = _module.lib
