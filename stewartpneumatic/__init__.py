"""StewartPneumatic: Python helpers around dist/StewartPneumatic.fmu (driving it from fmpy)."""
from .plant import FMU_PATH, INPUT_NAMES, CSPlant, Plant, simulate_held

__all__ = ["FMU_PATH", "INPUT_NAMES", "CSPlant", "Plant", "simulate_held"]
