"""Finding a controller: a built-in name or an installed ``mjlander.controllers`` entry point
(`mjlander.registry.CONTROLLERS`, imported on use), or code: ``package.module:Class`` or
``path/to/file.py:Class``.

Code runs only when the user says so. Named by ``--controller``, it is the user's own choice: a
file resolves against the working directory, a module is imported with the working directory on
``sys.path`` (a console script does not put it there). Named by a scenario file, which may come
from anyone, it is refused (`PluginError`, before anything is imported) unless the user passes
``--allow-plugin-code``; then a file resolves against the scenario's folder only, and a module is
imported with that folder on ``sys.path``.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import sys
from pathlib import Path
from typing import Any, Iterator

from mjlander_controllers.api import Controller

from mjlander.registry import CONTROLLERS, RegistryError
from mjlander.terminal import did_you_mean

ALLOW_OPTION = "--allow-plugin-code"


class PluginError(ValueError):
    """A controller name or path that cannot be resolved, or a class that is not a controller."""


def is_builtin(spec: str) -> bool:
    """A controller this project ships: naming it runs no code from outside mjlander."""
    return CONTROLLERS.is_builtin(spec)


def names_code(spec: str) -> bool:
    """Does ``spec`` name code to import (a module or a ``.py`` file), not a registered name?
    Decided without importing anything."""
    return ":" in spec and spec not in CONTROLLERS


def check_allowed(spec: str, base_dir: Path, allowed: bool) -> None:
    """Refuse a scenario's controller that names code, unless the user allowed it: one line
    saying what would have been imported and how to allow it."""
    if allowed or not names_code(spec):
        return
    target = spec.rpartition(":")[0]
    what = (f"the file {_file_path(target, base_dir)}" if target.endswith(".py")
            else f"the module '{target}'")
    raise PluginError(f"controller '{spec}': the scenario names code to import ({what}); nothing "
                      f"was imported. If you trust it: {ALLOW_OPTION}, or --controller '{spec}'")


def check_scenario(sc, allowed: bool) -> None:
    """`check_allowed` for the controller a scenario names, the error naming the file and key
    (a campaign's parent and ``mjlander run`` call it before importing the simulator)."""
    try:
        check_allowed(sc.controller.name, Path(sc.source).parent, allowed)
    except PluginError as exc:
        raise PluginError(f"{sc.source}: controller.name: {exc}") from None


def controller_class(spec: str, base_dir: Path | None = None) -> type:
    """The class ``spec`` names; code (a module or file) is looked for from ``base_dir`` (default:
    the working directory)."""
    if spec in CONTROLLERS:
        try:
            return _checked(CONTROLLERS.load(spec), spec)
        except RegistryError as exc:
            raise PluginError(str(exc)) from None
    if ":" not in spec:
        raise PluginError(f"controller '{spec}': {did_you_mean(spec, CONTROLLERS.names())}not a "
                          f"built-in or an entry point in '{CONTROLLERS.group}' "
                          f"({', '.join(CONTROLLERS.names())}), and not 'module:Class'")
    base = Path.cwd() if base_dir is None else Path(base_dir)
    target, _, cls_name = spec.rpartition(":")
    module = _load_file(target, spec, base) if target.endswith(".py") else _import(target, spec, base)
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


@contextlib.contextmanager
def _first_on_path(folder: Path) -> Iterator[None]:
    sys.path.insert(0, str(folder))
    try:
        yield
    finally:
        sys.path.remove(str(folder))


def _import(module_name: str, spec: str, base: Path):
    try:
        with _first_on_path(base):
            return importlib.import_module(module_name)
    except ImportError as exc:
        raise PluginError(f"controller '{spec}': cannot import '{module_name}': {exc}") from None
    except (Exception, SystemExit) as exc:  # the module's own code failed as it was imported
        raise PluginError(f"controller '{spec}': importing '{module_name}' failed: "
                          f"{type(exc).__name__}: {exc}") from None


def _file_path(path_text: str, base: Path) -> Path:
    return (base / path_text).resolve()  # an absolute path stays itself


def _load_file(path_text: str, spec: str, base: Path):
    path = _file_path(path_text, base)
    if not path.is_file():
        raise PluginError(f"controller '{spec}': file '{path_text}' not found in {base}")
    name = f"mjlander_plugin_{path.stem}"
    module_spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(module_spec)
    try:
        module_spec.loader.exec_module(module)
    except (Exception, SystemExit) as exc:
        raise PluginError(f"controller '{spec}': running {path} failed: "
                          f"{type(exc).__name__}: {exc}") from None
    return module


def _checked(cls: Any, spec: str) -> type:
    if not (isinstance(cls, type) and callable(getattr(cls, "reset", None))
            and callable(getattr(cls, "step", None))):
        raise PluginError(f"controller '{spec}': {cls!r} has no reset() and step()")
    return cls
