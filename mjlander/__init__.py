"""mjlander: a MuJoCo 6-DOF sandbox for powered descent and landing on the Moon and Mars.

Importing the package is cheap and does not import MuJoCo; the plant lives in submodules
(`mjlander.physics`, `mjlander.sim`), the flight-software door in `mjlander_controllers.api`.
"""



def __getattr__(name: str):
    """``__version__``, read on use from the installed distribution's metadata (pyproject.toml's
    ``version`` is the one place it is written)."""
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("mjlander")
        except PackageNotFoundError:  # a source tree on sys.path, not installed
            return "0+unknown"
    raise AttributeError(f"module 'mjlander' has no attribute {name!r}")
