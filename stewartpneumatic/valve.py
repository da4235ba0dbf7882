"""The valve's default sonic conductance (docs/model.md 8.3).

``valve_cv_for_kv(params)`` is the ISO 6358 sonic conductance C_v [m3/(s.Pa)] for which the
physical valve (valveModel = 2) has, at the home pose, the small-signal gain of the paper's
ideal valve k_v: the mean of its one-sided input gains d p_d_dot / dV at V = 0 equals
gamma1 R_g T_s k_v (1/v_p0 + 1/v_n0).  The home pose is the initial equilibrium of
docs/model.md s. 10 under gravity and the given external wrench; it is computed by the
independent Python reference (reference/, like paper_models.mechanical_block), so this needs the
repository checkout, not the FMU.
"""


def valve_cv_for_kv(params=None, F_ext=(0.0, 0.0, 0.0), M_ext=(0.0, 0.0, 0.0), **overrides):
    """C_v matching k_v at the home pose (docs/model.md 8.3).

    ``params``: a dict by modelDescription name (e.g. LinearModel.parameters or
    reference.load_params()); ``None`` reads the XML defaults, with ``overrides`` applied
    (``valve_cv_for_kv(m=100.0, k_v=6e-4)``).  At the defaults it returns 8.0817117e-9, the
    XML's default C_v.  Legs that differ (an offset c.g., a wrench) each need their own value;
    the mean of the six is returned."""
    try:
        import reference
    except ImportError as e:  # the package sits next to stewartpneumatic in the repository
        raise ImportError("valve_cv_for_kv uses the Python reference (reference/) of the "
                          "repository; run from the repository root") from e
    if params is None:
        params = reference.load_params(**overrides)
    elif overrides:
        params = {**params, **overrides}
    return reference.valve_cv_for_kv(params, F_ext, M_ext)
