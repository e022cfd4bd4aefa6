"""The plugin API reference cannot drift: every field of every message in mjlander_controllers.api
is documented in its dataclass's own docstring, and docs/api.md is what docs/make_api_reference.py
generates from those docstrings."""

from __future__ import annotations

import dataclasses
import importlib.util
import inspect

import pytest

from mjlander.paths import project_root
from mjlander_controllers import api, frames

_spec = importlib.util.spec_from_file_location("make_api_reference",
                                               project_root() / "docs" / "make_api_reference.py")
ref = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ref)

API_DATACLASSES = [obj for obj in vars(api).values()
                   if inspect.isclass(obj) and dataclasses.is_dataclass(obj) and obj.__module__ == api.__name__]


def test_the_reference_covers_every_dataclass_of_the_api():
    assert api.ActuatorCommand in API_DATACLASSES and len(API_DATACLASSES) >= 5
    assert set(ref.MESSAGES) == set(API_DATACLASSES)


@pytest.mark.parametrize("cls", API_DATACLASSES, ids=lambda c: c.__name__)
def test_every_field_is_documented_in_its_docstring(cls):
    missing, extra = ref.fields_documented(cls)
    assert not missing, f"{cls.__name__}: fields without an 'Attributes:' entry: {missing}"
    assert not extra, f"{cls.__name__}: 'Attributes:' entries that are no field: {extra}"
    _, entries = ref.split_docstring(cls)
    assert all(len(text) > 10 for text in entries.values()), entries


def test_an_undocumented_field_is_caught():
    @dataclasses.dataclass(frozen=True)
    class Command(api.ActuatorCommand):
        """A command with one field more.

        Attributes:
            main_throttle: documented.
        """

        tick_period_s: float = 0.0

    missing, extra = ref.fields_documented(Command)
    assert "tick_period_s" in missing and "jet_on_time_s" in missing and not extra


def test_every_public_function_and_method_has_a_docstring():
    functions = [fn for name, fn in vars(frames).items() if inspect.isfunction(fn)
                 and fn.__module__ == frames.__name__ and not name.startswith("_")]
    functions += [api.VehicleInfo.jet_torque_axes, api.Controller.reset, api.Controller.step]
    assert frames.rotation_matrix in functions
    assert [fn.__qualname__ for fn in functions if not inspect.getdoc(fn)] == []


def test_docs_api_md_is_current():
    assert ref.OUT.read_text() == ref.render(), "run: python docs/make_api_reference.py"
