"""cassie_control: Cassie's running controller (Yang & Posa) in Rust, for MuJoCo experiments.

The heavy lifting is in the Rust extension ``cassie_control._native``; this package adds the
MuJoCo harness and small helpers. Python is for experiments and tests, never inside the robot's
control loop.
"""

from __future__ import annotations

from pathlib import Path

from . import video as _video

_video.pick_gl_backend()  # before anything imports MuJoCo: EGL on a machine without a display

from . import _native  # noqa: E402

# Re-export every public name of the extension (classes, exceptions, functions): the bindings
# mirror the Rust API, and each binding module registers its own names.
_HELPERS = ["model_path", "config_path"]
__all__ = sorted(k for k in dir(_native) if not k.startswith("_")) + _HELPERS
globals().update({k: getattr(_native, k) for k in __all__ if k not in _HELPERS})

_FILES = {"urdf": "cassie.urdf", "mjcf": "cassie.xml", "table": "cassie.toml"}
#: The package's data: the models and the shipped settings (in the repository these are links
#: to ``models/cassie/`` and ``config/``; in a wheel, copies).
_PACKAGE = Path(__file__).resolve().parent


def model_path(kind: str = "mjcf") -> Path:
    """Path of a shipped model file: ``"urdf"``, ``"mjcf"`` or ``"table"`` (the source table),
    inside the installed package."""
    try:
        name = _FILES[kind]
    except KeyError:
        raise ValueError(f"model_path: kind must be one of {sorted(_FILES)}, got {kind!r}") from None
    path = _PACKAGE / "models" / name
    if not path.is_file():
        raise FileNotFoundError(f"model file {path} is missing from the package (a broken install?)")
    return path.resolve()


def config_path(name: str) -> Path:
    """Path of a shipped settings file inside the installed package, e.g. ``"estimator.toml"``
    or ``"joint_maps/menagerie_cassie.toml"`` (the repository's ``config/``)."""
    path = _PACKAGE / "config" / name
    if not path.is_file():
        raise FileNotFoundError(f"settings file {path} is missing from the package (a broken install?)")
    return path.resolve()
