"""The SITL's optional compiled pieces: which are built, and the switch to run without them.

Each compiled module (``setup.py``: ``sitl.servo._firmware``, ``sitl.physics._readout``) does
what a Python function beside it does, with the same results bit for bit (each has an equality
test that runs both). They are built by ``pip install`` when a C compiler is there and skipped
otherwise; :func:`load` returns the module, or None when it was not built or when
``UAMCTL_SITL_NATIVE=0`` (to measure or debug the Python paths). The companion (``uamctl``)
never uses them.
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType

ENV = "UAMCTL_SITL_NATIVE"


def enabled() -> bool:
    return os.environ.get(ENV, "1") != "0"


def load(name: str, *, force: bool = False) -> ModuleType | None:
    """The compiled module ``name`` (e.g. ``"sitl.servo._firmware"``), or None if it was not built
    or the switch is off (``force``: ignore the switch, for the equality tests)."""
    if not (force or enabled()):
        return None
    try:
        return importlib.import_module(name)
    except ImportError:
        return None
