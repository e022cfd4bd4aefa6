"""Where mjlander's data files live: ``assets/`` in a checkout, ``mjlander/_assets`` in a wheel."""

from __future__ import annotations

from pathlib import Path

_CHECKOUT_ASSETS = Path(__file__).resolve().parent.parent / "assets"
_INSTALLED_ASSETS = Path(__file__).resolve().parent / "_assets"  # pyproject maps assets/ here


def assets_root() -> Path:
    """The folder holding MJCF models, scenarios and gravity fields."""
    return _CHECKOUT_ASSETS if _CHECKOUT_ASSETS.is_dir() else _INSTALLED_ASSETS


def asset_path(*parts: str) -> Path:
    """Path of a file under the assets folder, e.g. ``asset_path("gravity", "LP165P.cof")``."""
    return assets_root().joinpath(*parts)


def project_root() -> Path:
    """The checkout's top folder (parent of ``assets/``); examples and user plugins resolve from it."""
    return assets_root().parent


def in_checkout() -> bool:
    """Whether the data files are a checkout's ``assets/`` (not an installed package's)."""
    return assets_root() == _CHECKOUT_ASSETS
