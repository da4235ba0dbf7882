"""Parameters and variable metadata read from the FMU's modelDescription.xml.

Nothing numeric is hard-coded here: every parameter value is the ``start`` attribute of a
``causality="parameter"`` variable of ``modelDescription/modelDescription.xml``.
"""
import functools
import os
import re
import xml.etree.ElementTree as ET

import numpy as np

DEFAULT_MD_PATH = os.path.join(
    os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
    "modelDescription", "modelDescription.xml")

# order of the per-leg states (docs/model.md section 9): x[5*(i-1)+k]
STATE_FIELDS = ("p_d", "x_pos", "x_pos_dot", "d", "d_dot")
N_LEGS = 6
N_STATES = 5 * N_LEGS


def _md_path(md_path):
    return os.path.abspath(md_path if md_path is not None else DEFAULT_MD_PATH)


@functools.lru_cache(maxsize=8)
def _read_variables(path):
    root = ET.parse(path).getroot()
    out = []
    for sv in root.iter("ScalarVariable"):
        rec = dict(sv.attrib)
        typ = next(iter(sv), None)
        rec["type"] = typ.tag if typ is not None else None
        if typ is not None:
            # Real: start/nominal/unit/derivative; Integer: start/min/max; Boolean: start
            for key in ("start", "nominal", "unit", "derivative", "min", "max"):
                if key in typ.attrib:
                    rec[key] = typ.attrib[key]
        out.append(rec)
    return tuple(out)


def model_variables(md_path=None):
    """All ScalarVariables of the modelDescription as a list of attribute dicts."""
    return [dict(v) for v in _read_variables(_md_path(md_path))]


def _alias(name):
    """Python-identifier alias of a structured name: 'pose0.z' -> 'pose0_z', 'c_B[1]' -> 'c_B_1'."""
    return re.sub(r"[^0-9A-Za-z_]+", "_", name).strip("_")


# Integer parameters of docs/model.md that the reference needs even if an (older)
# modelDescription.xml does not declare them: name -> (default, allowed values).
_INTEGER_DEFAULTS = {"frictionModel": (2, (1, 2)),    # model.md s. 7: 1 = smooth, 2 = stick-slip
                     "jointModel": (2, (1, 2))}       # model.md s. 6.1: 1 = free, 2 = joint stops


def _as_int(name, val):
    if isinstance(val, (bool, np.bool_)) or float(val) != int(val):
        raise ValueError(f"parameter {name!r} is an Integer: got {val!r}")
    return int(val)


def load_params(md_path=None, **overrides):
    """Parameter dict keyed by the modelDescription variable names (e.g. 'r_A', 'c_B[1]',
    'pose0.z'), values = the XML ``start`` defaults (Real -> float, Integer -> int), then
    ``overrides`` applied.

    Overrides use the exact XML names (``load_params(**{'pose0.z': 0.65})``); as a convenience the
    identifier alias with non-word characters replaced by '_' is accepted too
    (``load_params(pose0_z=0.65, c_B_3=0.02)``).  Unknown names raise KeyError.  Integer
    parameters (``frictionModel``, ``valveModel``, ``jointModel``) must get integral values inside
    the XML's min/max.  ``frictionModel`` defaults to 2 (stick-slip, docs/model.md s. 7) and
    ``jointModel`` to 2 (joint stops, s. 6.1) if the XML lacks them.
    """
    params = {}
    limits = {}
    for v in _read_variables(_md_path(md_path)):
        if v.get("causality") != "parameter":
            continue
        name, typ = v["name"], v.get("type")
        if typ == "Real":
            params[name] = float(v["start"])
        elif typ in ("Integer", "Enumeration"):  # Enumeration: cs.method (the FMU's CS solver)
            params[name] = _as_int(name, v["start"])
            limits[name] = (int(v["min"]) if "min" in v else None,
                            int(v["max"]) if "max" in v else None)
        else:
            raise ValueError(f"parameter {name!r}: {typ} parameters are not supported")
    for name, (default, allowed) in _INTEGER_DEFAULTS.items():
        if name not in params:
            params[name] = default
            limits[name] = (min(allowed), max(allowed))
    aliases = {_alias(k): k for k in params}
    for key, val in overrides.items():
        name = key if key in params else aliases.get(key)
        if name is None:
            raise KeyError(f"unknown parameter {key!r}; known: {sorted(params)}")
        if isinstance(params[name], int):
            val = _as_int(name, val)
            lo, hi = limits.get(name, (None, None))
            if (lo is not None and val < lo) or (hi is not None and val > hi):
                raise ValueError(f"parameter {name!r} = {val} outside [{lo}, {hi}]")
            params[name] = val
        else:
            params[name] = float(val)
    return params


def output_names(md_path=None):
    """Names of the causality="output" variables, in modelDescription order."""
    return [v["name"] for v in _read_variables(_md_path(md_path)) if v.get("causality") == "output"]


def state_names():
    return [f"leg[{i}].{f}" for i in range(1, N_LEGS + 1) for f in STATE_FIELDS]


def state_nominals(md_path=None):
    """Nominal value of each of the 30 states (modelDescription ``nominal``, 1.0 if absent)."""
    by_name = {v["name"]: v for v in _read_variables(_md_path(md_path))}
    return [float(by_name.get(n, {}).get("nominal", 1.0)) for n in state_names()]
