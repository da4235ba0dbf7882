"""StewartPneumatic: Python helpers around dist/StewartPneumatic.fmu (driving it from fmpy) and
linear state-space models of it (stewartpneumatic.linear, docs/state_space.md)."""
from .plant import FMU_PATH, INPUT_NAMES, CSPlant, Plant, simulate_held
from .linear import LinearModel, linearize, linearize_plant
from .valve import valve_cv_for_kv

__all__ = ["FMU_PATH", "INPUT_NAMES", "CSPlant", "Plant", "simulate_held",
           "LinearModel", "linearize", "linearize_plant", "valve_cv_for_kv"]
