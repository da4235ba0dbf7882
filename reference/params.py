"""Parameters and variable metadata read from the FMU's modelDescription.xml.

Nothing numeric is hard-coded here: every parameter value is the ``start`` attribute of a
``causality="parameter"`` variable of ``modelDescription/modelDescription.xml``.
"""
import functools
import os
import re
import xml.etree.ElementTree as ET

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
        real = sv.find("Real")
        rec = dict(sv.attrib)
        if real is not None:
            for key in ("start", "nominal", "unit", "derivative"):
                if key in real.attrib:
                    rec[key] = real.attrib[key]
            rec["type"] = "Real"
        else:
            rec["type"] = next(iter(sv)).tag if len(sv) else None
        out.append(rec)
    return tuple(out)


def model_variables(md_path=None):
    """All ScalarVariables of the modelDescription as a list of attribute dicts."""
    return [dict(v) for v in _read_variables(_md_path(md_path))]


def _alias(name):
    """Python-identifier alias of a structured name: 'pose0.z' -> 'pose0_z', 'c_B[1]' -> 'c_B_1'."""
    return re.sub(r"[^0-9A-Za-z_]+", "_", name).strip("_")


def load_params(md_path=None, **overrides):
    """Parameter dict keyed by the modelDescription variable names (e.g. 'r_A', 'c_B[1]',
    'pose0.z'), values = the XML ``start`` defaults as floats, then ``overrides`` applied.

    Overrides use the exact XML names (``load_params(**{'pose0.z': 0.65})``); as a convenience the
    identifier alias with non-word characters replaced by '_' is accepted too
    (``load_params(pose0_z=0.65, c_B_3=0.02)``).  Unknown names raise KeyError.
    """
    params = {}
    for v in _read_variables(_md_path(md_path)):
        if v.get("causality") == "parameter":
            if v.get("type") != "Real":
                raise ValueError(f"parameter {v['name']!r}: non-Real parameters are not supported")
            params[v["name"]] = float(v["start"])
    aliases = {_alias(k): k for k in params}
    for key, val in overrides.items():
        name = key if key in params else aliases.get(key)
        if name is None:
            raise KeyError(f"unknown parameter {key!r}; known: {sorted(params)}")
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
