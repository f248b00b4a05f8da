"""Access to the MJCF fragments and textures in the top-level ``assets/`` folder.

``assets/`` installs as the package ``hdfrms_mj.assets`` (pyproject's package-dir); from a
source checkout that is not installed, the folder is read directly.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

_SOURCE = Path(__file__).resolve().parents[2] / "assets"


def asset_path(name: str) -> Path:
    """Path of an asset file, installed or in the source tree."""
    try:
        ref = resources.files("hdfrms_mj.assets").joinpath(name)
        if ref.is_file():
            return Path(str(ref))
    except ModuleNotFoundError:
        pass
    return _SOURCE / name


def asset_text(name: str) -> str:
    return asset_path(name).read_text(encoding="utf-8")
