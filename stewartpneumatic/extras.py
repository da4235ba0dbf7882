"""The optional parts of the package and the extras that bring them (pyproject.toml's
[project.optional-dependencies]): a module that needs one says so in one line instead of a
ModuleNotFoundError traceback.

    pip install 'stewartpneumatic[plot]'      matplotlib: the examples' plots
    pip install 'stewartpneumatic[animate]'   matplotlib, pandas: stewartpneumatic.animate
    pip install 'stewartpneumatic[sweep]'     Dask, pandas, pyarrow, tqdm, PyYAML, matplotlib:
                                              stewartpneumatic.sweep (and animate)
"""
from importlib.util import find_spec

# extra -> the importable modules it provides (import name, distribution name)
EXTRAS = {
    "plot": [("matplotlib", "matplotlib")],
    "animate": [("matplotlib", "matplotlib"), ("pandas", "pandas")],
    "sweep": [("dask", "dask"), ("distributed", "distributed"), ("pandas", "pandas"), ("pyarrow", "pyarrow"),
              ("tqdm", "tqdm"), ("yaml", "PyYAML"), ("matplotlib", "matplotlib")],
}


class MissingExtra(ImportError):
    """An optional dependency is not installed; the message names the extra that installs it."""


def missing(extra):
    """The distributions of extra that cannot be imported here."""
    out = []
    for mod, dist in EXTRAS[extra]:
        try:
            found = find_spec(mod) is not None
        except (ImportError, ValueError):   # a module set to None in sys.modules, a broken package
            found = False
        if not found:
            out.append(dist)
    return out


def require(extra, what):
    """Raise MissingExtra (one line: what needs which packages, and the pip command) unless every
    module of extra can be imported."""
    m = missing(extra)
    if m:
        raise MissingExtra(f"{what} needs {', '.join(m)}, not installed here: "
                           f"pip install 'stewartpneumatic[{extra}]'")


def require_or_exit(extra, what):
    """require() for a command line: the one-line message and exit status 1, no traceback."""
    try:
        require(extra, what)
    except MissingExtra as e:
        raise SystemExit(f"error: {e}") from None
