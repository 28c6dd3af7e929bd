"""cassie_control: Cassie's running controller (Yang & Posa) in Rust, for MuJoCo experiments.

The heavy lifting is in the Rust extension ``cassie_control._native``; this package adds the
MuJoCo harness and small helpers. Python is for experiments and tests, never inside the robot's
control loop.
"""

from __future__ import annotations

from pathlib import Path

from . import _native
from ._native import MODELS_DIR as _MODELS_DIR

# Re-export every public name of the extension (classes, exceptions, functions): the bindings
# mirror the Rust API, and each binding module registers its own names.
__all__ = sorted(k for k in dir(_native) if not k.startswith("_") and k != "MODELS_DIR") + ["model_path"]
globals().update({k: getattr(_native, k) for k in __all__ if k != "model_path"})

_FILES = {"urdf": "cassie.urdf", "mjcf": "cassie.xml", "table": "cassie.toml"}


def model_path(kind: str = "mjcf") -> Path:
    """Path of a shipped model file: ``"urdf"``, ``"mjcf"`` or ``"table"`` (the source table)."""
    try:
        name = _FILES[kind]
    except KeyError:
        raise ValueError(f"model_path: kind must be one of {sorted(_FILES)}, got {kind!r}") from None
    for folder in (Path(__file__).parent / "models", Path(_MODELS_DIR)):
        path = (folder / name).resolve()
        if path.is_file():
            return path
    raise FileNotFoundError(f"model file {name} not found (looked in the package and {_MODELS_DIR})")
