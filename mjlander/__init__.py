"""mjlander: a MuJoCo 6-DOF sandbox for powered descent and landing on the Moon and Mars.

Importing the package is cheap and does not import MuJoCo; the plant lives in submodules
(`mjlander.physics`, `mjlander.sim`), the flight-software door in `mjlander_controllers.api`.
"""

__version__ = "0.1.0"
