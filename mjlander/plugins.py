"""Finding a controller: a built-in name or an installed ``mjlander.controllers`` entry point
(`mjlander.registry.CONTROLLERS`, imported on use), or an explicit ``package.module:Class`` /
``path/to/file.py:Class`` given by the user. Nothing else is imported."""

from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path
from typing import Any

from mjlander_controllers.api import Controller

from .paths import project_root
from .registry import CONTROLLERS, RegistryError


class PluginError(ValueError):
    """A controller name or path that cannot be resolved, or a class that is not a controller."""


def is_builtin(spec: str) -> bool:
    """A controller this project ships: naming it runs no code from outside mjlander."""
    return CONTROLLERS.is_builtin(spec)


def controller_class(spec: str, base_dir: Path | None = None) -> type:
    if spec in CONTROLLERS:
        try:
            return _checked(CONTROLLERS.load(spec), spec)
        except RegistryError as exc:
            raise PluginError(str(exc)) from None
    if ":" not in spec:
        raise PluginError(f"controller '{spec}': not a built-in or an entry point in "
                          f"'{CONTROLLERS.group}' ({', '.join(CONTROLLERS.names())}), and not "
                          "'module:Class'")
    target, _, cls_name = spec.rpartition(":")
    module = _load_file(target, spec, base_dir) if target.endswith(".py") else _import(target, spec)
    if not hasattr(module, cls_name):
        raise PluginError(f"controller '{spec}': module has no attribute '{cls_name}'")
    return _checked(getattr(module, cls_name), spec)


def make_controller(spec: str, params: dict[str, Any], base_dir: Path | None = None) -> Controller:
    cls = controller_class(spec, base_dir)
    try:
        return cls(**params)
    except (TypeError, ValueError) as exc:  # unexpected keyword / a value the controller rejects
        raise PluginError(f"controller '{spec}': bad parameters: {exc}") from None
    except (Exception, SystemExit) as exc:  # a controller that cannot start: bad input too
        raise PluginError(f"controller '{spec}': construction failed: "
                          f"{type(exc).__name__}: {exc}") from None


def _import(module_name: str, spec: str):
    try:
        return importlib.import_module(module_name)
    except ImportError as exc:
        raise PluginError(f"controller '{spec}': cannot import '{module_name}': {exc}") from None


def _load_file(path_text: str, spec: str, base_dir: Path | None):
    candidates = [Path(path_text)]
    if base_dir is not None:
        candidates.append(base_dir / path_text)
    candidates.append(project_root() / path_text)
    for path in candidates:
        if path.is_file():
            name = f"mjlander_plugin_{path.stem}"
            module_spec = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(module_spec)
            module_spec.loader.exec_module(module)
            return module
    raise PluginError(f"controller '{spec}': file '{path_text}' not found")


def _checked(cls: Any, spec: str) -> type:
    if not (isinstance(cls, type) and callable(getattr(cls, "reset", None))
            and callable(getattr(cls, "step", None))):
        raise PluginError(f"controller '{spec}': {cls!r} has no reset() and step()")
    return cls
