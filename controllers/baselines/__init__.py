"""Classic terminal powered-descent guidance baselines on any mjlander vehicle: ZEM/ZEV (Guo,
Hawkins & Wie 2013), Apollo-style polynomial (Klumpp 1974), and lossless convexification
(Acikmese & Ploen 2007, `lcvx`, needs the ``baselines`` extra: cvxpy, Clarabel). Vehicle facts come
from `VehicleInfo` only; `tracking` says how each vehicle's engines realise the command."""

from .polynomial import Polynomial
from .zem_zev import ZemZev

__all__ = ["Polynomial", "ZemZev"]  # Lcvx: mjlander_controllers.baselines.lcvx (imports cvxpy on use)
