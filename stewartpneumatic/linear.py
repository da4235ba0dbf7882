"""Linear state-space models of the StewartPneumatic FMUs at an operating point.

    from stewartpneumatic import linearize
    lin = linearize()                      # static equilibrium at pose0, sliding friction
    lin.A, lin.B, lin.C, lin.D             # 30x30, 30x12, ny x30, ny x12 (SI units)
    two = linearize(plant="two")           # the two-chamber FMU (docs/model.md 8.5): 36 states
    print(lin.modes_table()); print(lin.ranks())
    lin.to_npz("lin.npz"); lin.to_mat("lin.mat"); sys = lin.to_control()   # python-control

How the matrices are computed (docs/state_space.md): a Model Exchange instance of the FMU is
initialised at the operating point (the FMU computes the static equilibrium itself, docs/model.md
s. 10) and every column of

    [A B] = d der(x) / d(x, u),        [C D] = d y / d(x, u)

is one call of fmi2GetDirectionalDerivative with a unit seed on one known (a state or an input).
The FMU differentiates by central differences in its current discrete modes with a step of 1e-6
of the known's nominal value (forward kinematics converged to rounding), so the entries are
accurate to about 1e-9 relative to the scale of their row.

States: those of the FMU's modelDescription (its <Derivatives>), per leg i = 1..6 -- the default
FMU (docs/model.md s. 9) ``leg[i].p_d, leg[i].x_pos, leg[i].x_pos_dot, leg[i].d, leg[i].d_dot``
(30, STATE_NAMES), the two-chamber FMU (s. 8.5) ``leg[i].p_p, leg[i].p_n`` instead of ``p_d``
(36); ``LinearModel.state_fields`` is the per-leg layout read from the names.  Inputs ``u[1..6]``
(valve voltages), ``F_ext[1..3]``, ``M_ext[1..3]`` (external wrench at p, base frame), the same
in both FMUs.  All matrices act on deviations from the operating point:
x = x0 + dx, u = u0 + du, y = y0 + dy, d(dx)/dt = dx0 + A dx + B du (dx0 = 0 at an equilibrium).

Friction (the operating point is at rest, where friction is not differentiable):

* ``friction='slip'`` (default): the *sliding* regime.  The FMU is instantiated with
  frictionModel = 1 and F_c0 = F_s0 = 0: while a piston slides, the Coulomb force F_c0 sgn(v)
  is constant and has zero derivative, so friction is exactly the viscous b v.  This is the
  model a controller designer wants for a platform that moves.
* ``friction='stuck'``: frictionModel = 2 (exact stick-slip), default parameters: at rest every
  piston is stuck, its x_pos and x_pos_dot have zero derivatives (zero rows; the x_pos_dot
  columns are zero too, x_pos still loads the platform through the rod): the linearisation of
  the stuck mode, valid only until the pressure force breaks the piston away.
* ``friction='smooth'``: frictionModel = 1 with the default F_c0, F_s0: the tanh-regularised law,
  whose slope at v = 0 is b + F_s0 / v_eps = 3e4 N s/m, a very stiff damper.
* ``friction=None``: the FMU's parameters as given in ``params`` (no preset).
"""
from __future__ import annotations

import ctypes
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .fmpy_compat import release_instance
from .plant import INPUT_NAMES, plant_fmu

N_LEGS = 6
# the default FMU's state layout (docs/model.md s. 9; public API).  A LinearModel reads its own
# layout from its state names (LinearModel.state_fields): the two-chamber FMU's is
# ("p_p", "p_n", "x_pos", "x_pos_dot", "d", "d_dot")
STATE_FIELDS = ("p_d", "x_pos", "x_pos_dot", "d", "d_dot")
STATE_NAMES = [f"leg[{i}].{f}" for i in range(1, N_LEGS + 1) for f in STATE_FIELDS]
# per-leg state fields that are chamber pressures (the 'pressure part' of a mode); the other
# fields modes() knows are the piston's x_pos, x_pos_dot and the leg's d, d_dot
PRESSURE_FIELDS = ("p_d", "p_p", "p_n")
POSE_NAMES = ("x", "y", "z", "alpha", "beta", "gamma")
POSE_OUTPUTS = [f"pose.{n}" for n in POSE_NAMES]
LEG_OUTPUTS = [f"leg[{i}].d" for i in range(1, N_LEGS + 1)]
DEFAULT_OUTPUTS = LEG_OUTPUTS + POSE_OUTPUTS
VALVE_INPUTS = INPUT_NAMES[:6]

FRICTION_PRESETS = {
    "slip": {"frictionModel": 1, "F_c0": 0.0, "F_s0": 0.0},
    "stuck": {"frictionModel": 2},
    "smooth": {"frictionModel": 1},
}

# mode kinds of LinearModel.modes()
KIND_TEXT = {
    "integrator": "valve integrator (air mass <-> leg position)",
    "rigid-air": "rigid-body mode on the air springs",
    "rigid-rod": "rigid-body mode on the rods (pistons held)",
    "piston": "piston mode (M_p on rod + air spring)",
    "pressure": "pressure mode",
    "mean-pressure": "mean chamber pressure (moves nothing)",
    "frozen": "frozen piston state (stuck)",
    "other": "other",
}


def state_layout(state_names, n_legs=N_LEGS):
    """The per-leg fields of a state vector ordered leg by leg, ``leg[1].f_1 .. leg[1].f_k,
    leg[2].f_1, ...`` (e.g. ('p_p', 'p_n', 'x_pos', ...) from 'leg[1].p_p', ...), or None if the
    names are not that layout for legs 1..n_legs."""
    names = list(state_names)
    first = [re.fullmatch(r"leg\[1\]\.(.+)", n) for n in names]
    fields = []
    for m in first:
        if not m:
            break
        fields.append(m.group(1))
    if not fields or len(names) != n_legs * len(fields):
        return None
    if names != [f"leg[{i}].{f}" for i in range(1, n_legs + 1) for f in fields]:
        return None
    return tuple(fields)


def _clusters(lam, rtol=1e-6):
    """Groups (index lists) of numerically repeated eigenvalues."""
    out = []
    for i in np.argsort(np.abs(lam), kind="stable"):
        for c in out:
            l0 = lam[c[0]]
            if abs(lam[i] - l0) <= rtol * max(1.0, abs(l0)):
                c.append(int(i))
                break
        else:
            out.append([int(i)])
    return out


# --------------------------------------------------------------------------- names and patterns
def _expand(patterns, universe, what):
    """Names from exact names or shell-style patterns ('*', '?'; brackets are literal)."""
    out = []
    for p in patterns:
        if p in universe:
            out.append(p)
            continue
        rx = "^" + ".*".join(".".join(re.escape(s) for s in part.split("?")) for part in p.split("*")) + "$"
        hits = [n for n in universe if re.match(rx, n)]
        if not hits:
            raise KeyError(f"no {what} named or matching {p!r}")
        out.extend(hits)
    seen = set()
    return [n for n in out if not (n in seen or seen.add(n))]


# --------------------------------------------------------------------------- the model
@dataclass
class LinearModel:
    """d(dx)/dt = dx0 + A dx + B du,  dy = C dx + D du  about (x0, u0, y0); SI units.

    ``units`` maps every state, input and output name to its unit; ``*_nominals`` are the
    modelDescription nominal values (used to scale the matrices for ranks and plots)."""
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: list
    input_names: list
    output_names: list
    state_units: list
    input_units: list
    output_units: list
    x0: np.ndarray
    u0: np.ndarray
    y0: np.ndarray
    dx0: np.ndarray
    pose0: np.ndarray
    friction: str | None = "slip"
    parameters: dict = field(default_factory=dict)
    state_nominals: np.ndarray | None = None
    input_nominals: np.ndarray | None = None
    output_nominals: np.ndarray | None = None
    P_pose_d: np.ndarray | None = None   # d(pose)/d(leg lengths) at x0 (J_q^-1), for mode shapes
    fmu: str = ""
    # the joints resting on their stops at the operating point (jointModel = 2, docs/model.md 6.1):
    # names "leg[i].A" (base joint) and "leg[i].B" (platform joint); their contact stiffness is in A
    joints_in_contact: list = field(default_factory=list)

    # ----------------------------------------------------------------- basic properties
    @property
    def n_states(self):
        return self.A.shape[0]

    @property
    def state_fields(self):
        """The per-leg state layout read from the state names: STATE_FIELDS for the default FMU,
        ('p_p', 'p_n', 'x_pos', 'x_pos_dot', 'd', 'd_dot') for the two-chamber FMU; None if the
        states are not six legs of the same fields."""
        return state_layout(self.state_names)

    @property
    def pressure_fields(self):
        """The chamber-pressure fields of the layout: ('p_d',) or ('p_p', 'p_n')."""
        return tuple(f for f in (self.state_fields or ()) if f in PRESSURE_FIELDS)

    @property
    def units(self):
        return dict(zip(self.state_names + self.input_names + self.output_names,
                        self.state_units + self.input_units + self.output_units))

    @property
    def equilibrium_residual(self):
        """max_i |der(x_i)| / nominal_i at the operating point [1/s] (0 at an equilibrium)."""
        return float(np.max(np.abs(self.dx0) / self.state_nominals))

    @property
    def is_equilibrium(self):
        """True when der(x) at the operating point is rounding noise (< 1e-6 nominal per s).
        Not an equilibrium: u0 != 0 (the valves move the pistons), or a state given by hand."""
        return self.equilibrium_residual < 1e-6

    def index(self, names, kind="state"):
        lst = {"state": self.state_names, "input": self.input_names, "output": self.output_names}[kind]
        names = [names] if isinstance(names, str) else list(names)
        return [lst.index(n) for n in _expand(names, lst, kind)]

    def subsystem(self, inputs=None, outputs=None):
        """The same model restricted to some inputs (columns of B, D) and outputs (rows of C, D);
        names or patterns ('u[*]', 'leg[*].d')."""
        iu = self.index(inputs, "input") if inputs is not None else list(range(len(self.input_names)))
        iy = self.index(outputs, "output") if outputs is not None else list(range(len(self.output_names)))
        kw = dict(self.__dict__)
        kw.update(B=self.B[:, iu], D=self.D[np.ix_(iy, iu)], C=self.C[iy],
                  input_names=[self.input_names[k] for k in iu],
                  input_units=[self.input_units[k] for k in iu], u0=self.u0[iu],
                  input_nominals=self.input_nominals[iu],
                  output_names=[self.output_names[k] for k in iy],
                  output_units=[self.output_units[k] for k in iy], y0=self.y0[iy],
                  output_nominals=self.output_nominals[iy])
        return LinearModel(**kw)

    def scaled(self):
        """(A, B, C, D) in nominal-scaled variables x = Tx xs, u = Tu us, y = Ty ys (T diagonal of
        the nominals): dimensionless except for 1/s, all entries of comparable size."""
        tx, tu, ty = self.state_nominals, self.input_nominals, self.output_nominals
        return (self.A * tx[None, :] / tx[:, None], self.B * tu[None, :] / tx[:, None],
                self.C * tx[None, :] / ty[:, None], self.D * tu[None, :] / ty[:, None])

    # ----------------------------------------------------------------- exports
    def _arrays(self):
        return dict(A=self.A, B=self.B, C=self.C, D=self.D, x0=self.x0, u0=self.u0, y0=self.y0,
                    dx0=self.dx0, pose0=self.pose0,
                    state_names=np.array(self.state_names), input_names=np.array(self.input_names),
                    output_names=np.array(self.output_names),
                    state_units=np.array(self.state_units), input_units=np.array(self.input_units),
                    output_units=np.array(self.output_units),
                    state_nominals=self.state_nominals, input_nominals=self.input_nominals,
                    output_nominals=self.output_nominals,
                    P_pose_d=self.P_pose_d if self.P_pose_d is not None else np.zeros((0, 0)),
                    friction=np.array(str(self.friction)),
                    parameter_names=np.array(list(self.parameters), dtype=str),
                    parameter_values=np.array([float(v) for v in self.parameters.values()]),
                    joints_in_contact=np.array(list(self.joints_in_contact), dtype=str),
                    fmu=np.array(self.fmu))

    def to_npz(self, path):
        """Write everything to a .npz (numpy.load(path) or LinearModel.from_npz(path))."""
        np.savez(path, **self._arrays())
        return Path(path)

    @classmethod
    def from_npz(cls, path):
        z = np.load(path, allow_pickle=False)
        lst = lambda k: [str(s) for s in z[k]]  # noqa: E731
        fr = str(z["friction"])
        P = z["P_pose_d"]
        return cls(A=z["A"], B=z["B"], C=z["C"], D=z["D"], state_names=lst("state_names"),
                   input_names=lst("input_names"), output_names=lst("output_names"),
                   state_units=lst("state_units"), input_units=lst("input_units"),
                   output_units=lst("output_units"), x0=z["x0"], u0=z["u0"], y0=z["y0"],
                   dx0=z["dx0"], pose0=z["pose0"], friction=None if fr == "None" else fr,
                   parameters=dict(zip(lst("parameter_names"), (float(v) for v in z["parameter_values"]))),
                   state_nominals=z["state_nominals"], input_nominals=z["input_nominals"],
                   output_nominals=z["output_nominals"], P_pose_d=P if P.size else None,
                   fmu=str(z["fmu"]),
                   joints_in_contact=lst("joints_in_contact") if "joints_in_contact" in z else [])

    def to_mat(self, path):
        """Write a MATLAB .mat file (scipy.io.savemat): A, B, C, D, x0, u0, y0, dx0, pose0 as
        double matrices, the names and units as cell arrays of char (MATLAB: ss(A, B, C, D,
        'StateName', state_names, 'InputName', input_names, 'OutputName', output_names))."""
        from scipy.io import savemat

        def cell(strings):
            c = np.empty((len(strings), 1), dtype=object)
            for k, s in enumerate(strings):
                c[k, 0] = s
            return c

        a = self._arrays()
        out = {k: a[k] for k in ("A", "B", "C", "D", "state_nominals", "input_nominals", "output_nominals")}
        for k in ("x0", "u0", "y0", "dx0", "pose0"):
            out[k] = np.asarray(a[k], float).reshape(-1, 1)
        for k in ("state_names", "input_names", "output_names", "state_units", "input_units",
                  "output_units"):
            out[k] = cell(list(getattr(self, k)))
        out["friction"] = str(self.friction)
        out["parameter_names"] = cell(list(self.parameters))
        out["parameter_values"] = np.array([float(v) for v in self.parameters.values()]).reshape(-1, 1)
        savemat(path, out, oned_as="column")
        return Path(path)

    def to_control(self, inputs=None, outputs=None):
        """python-control StateSpace with the signal names attached ('.' is not allowed in
        python-control names and becomes '_': 'leg[1].d' -> 'leg[1]_d').  python-control is
        optional: without it this raises ImportError saying how to install it
        (``pip install control``)."""
        try:
            import control
        except ImportError as e:
            raise ImportError("LinearModel.to_control needs python-control, which is not installed "
                              "(pip install control); the matrices are in .A/.B/.C/.D") from e
        m = self.subsystem(inputs, outputs) if (inputs is not None or outputs is not None) else self
        fix = lambda names: [n.replace(".", "_") for n in names]  # noqa: E731
        return control.ss(m.A, m.B, m.C, m.D, states=fix(m.state_names), inputs=fix(m.input_names),
                          outputs=fix(m.output_names))

    # ----------------------------------------------------------------- linear responses
    def discretize(self, ts):
        """Exact zero-order-hold discretisation (Ad, Bd) for sample time ts."""
        return zoh(self.A, self.B, ts)

    def simulate(self, t, du, dx_init=None):
        """Deviation response to inputs du[k] held on [t_k, t_k+1) (exact for the linear model,
        t uniformly spaced; includes the drift dx0 if the point is not an equilibrium).
        Returns (dx[len(t), n], dy[len(t), ny])."""
        t = np.asarray(t, float)
        du = np.atleast_2d(np.asarray(du, float))
        if du.shape[0] == 1:
            du = np.repeat(du, len(t), axis=0)
        ts = t[1] - t[0]
        if not np.allclose(np.diff(t), ts, rtol=1e-9, atol=0):
            raise ValueError("simulate needs a uniformly spaced time grid")
        # the drift dx0 enters as a constant extra input
        Bx = np.hstack([self.B, self.dx0[:, None]])
        Ad, Bd = zoh(self.A, Bx, ts)
        x = np.zeros(self.n_states) if dx_init is None else np.asarray(dx_init, float)
        X = np.empty((len(t), self.n_states))
        for k in range(len(t)):
            X[k] = x
            x = Ad @ x + Bd @ np.append(du[k], 1.0)
        Y = X @ self.C.T + du @ self.D.T
        return X, Y

    def freqresp(self, w, inputs=None, outputs=None):
        """Frequency response H(j w) [len(w), ny, nu] (w in rad/s)."""
        m = self.subsystem(inputs, outputs) if (inputs is not None or outputs is not None) else self
        n = m.n_states
        H = np.empty((len(w), m.C.shape[0], m.B.shape[1]), complex)
        for k, wk in enumerate(np.asarray(w, float)):
            H[k] = m.C @ np.linalg.solve(1j * wk * np.eye(n) - m.A, m.B) + m.D
        return H

    def zeros(self, input, output):
        """Finite invariant zeros of the SISO channel input -> output (generalised eigenvalues
        of the Rosenbrock pencil, in nominal-scaled variables)."""
        from scipy.linalg import eigvals
        m = self.subsystem([input], [output])
        A, B, C, D = m.scaled()
        n = A.shape[0]
        M = np.block([[A, B], [C, D]])
        N = np.zeros_like(M)
        N[:n, :n] = np.eye(n)
        z = eigvals(M, N)
        z = z[np.isfinite(z)]
        return z[np.abs(z) < 1e8 * max(1.0, np.max(np.abs(np.linalg.eigvals(A))))]

    # ----------------------------------------------------------------- analysis
    def eigenvalues(self):
        return np.linalg.eigvals(self.A)

    def modes(self):
        """One row (dict) per eigenvalue, complex pairs as one row (the eigenvalue with Im > 0),
        sorted by natural frequency.  Keys: eigenvalue; freq_hz = |lambda| / 2 pi (natural
        frequency); damped_hz = |Im| / 2 pi; zeta = -Re / |lambda| (nan for a zero eigenvalue);
        tau_s = 1/|Re| for a real one; pair; kind (KIND_TEXT); participation (per state field of
        the layout, state_fields -- p_d/x_pos/x_pos_dot/d/d_dot, or p_p/p_n/... for the
        two-chamber FMU: participation factors |w_k v_k| of the mode, for a repeated eigenvalue
        |diag(V_c W_c)| of its spectral projector, which does not depend on the eigenvector basis
        the eigen-solver picks; independent of the units or scaling of the states; summing to 1); dominant (the fields with
        >= 15 %); cluster (index of the group of repeated eigenvalues it belongs to; symmetric
        modes come in pairs); shape (rigid-body modes: the pose components of the mode's
        cluster, from d(pose)/d(leg lengths) applied to the leg-length part of the
        eigenvectors, rotations weighted by the platform radius r_B).

        Zero eigenvalues are split by structure: 'frozen' = a state whose derivative is
        identically zero (a stuck piston's x_pos, x_pos_dot), 'pressure' = a state driven only by
        the inputs and feeding nothing (a stuck piston's p_d, or p_p, p_n), 'mean-pressure' = a
        further combination of the chamber pressures that feeds nothing (two-chamber FMU, sliding:
        p_p and p_n raised together change no force; the null space of A's pressure columns),
        'integrator' = the rest (the valve integrators: leg position <-> air mass, whose conserved
        quantity is p_d - (a - b) x_pos).  The kind of a mode takes the pressure fields together
        (p_d, or p_p + p_n).  When there are mean-pressure modes, the zero eigenspace is split
        into them and its orthogonal complement (nominal-scaled) for the participation factors."""
        A = self.A
        lam, V = np.linalg.eig(A)
        W = np.linalg.inv(V)                     # rows: left eigenvectors, W V = I
        part = np.abs(W.T * V)                   # participation of state k in mode i
        clusters = _clusters(lam)
        fields = self.state_fields
        nf = len(fields) if fields else 0
        zero_tol = 1e-8 * max(1.0, float(np.max(np.abs(lam))))
        # structural zero modes
        rs = np.max(np.abs(A), axis=1)
        zero_row = np.all(np.abs(A) <= 1e-12 * max(1.0, rs.max()), axis=1)
        zero_col = np.all(np.abs(A) <= 1e-12 * max(1.0, rs.max()), axis=0)
        has_input = np.any(self.B != 0, axis=1)
        n_frozen = int(np.sum(zero_row & ~has_input))
        n_press = int(np.sum(zero_row & has_input & zero_col))
        n_mean, Rm = self._mean_pressure_space(zero_col)
        zero_kinds = ["frozen"] * n_frozen + ["pressure"] * n_press + ["mean-pressure"] * n_mean
        zero_part = {}
        if n_mean:
            zero_part = self._zero_participation(lam, V, zero_tol, Rm)
        press = list(self.pressure_fields)

        def fields_of(p):
            p = p / p.sum() if p.sum() > 0 else p
            return {f: float(p[k::nf].sum()) for k, f in enumerate(fields)} if fields else {}

        def dominant_of(pf):
            if len(press) > 1:              # the chamber pressures together ('p_p+p_n')
                pf = {"+".join(press): sum(pf[f] for f in press),
                      **{f: v for f, v in pf.items() if f not in press}}
            return [f for f, v in sorted(pf.items(), key=lambda kv: -kv[1]) if v >= 0.15][:3]

        rows = []
        for ci, idx in enumerate(clusters):
            lam_c = lam[idx].mean()
            is_zero = abs(lam_c) <= zero_tol
            # one row per eigenvalue of the cluster with Im >= 0 (pairs: the partner is implied)
            pair = (not is_zero) and abs(lam_c.imag) > 1e-9 * abs(lam_c)
            if pair and lam_c.imag < 0:
                continue
            # a repeated eigenvalue: the diagonal of its spectral projector V_c W_c, which is the
            # eigenspace's alone (the sum of |w_k v_k| over the members would depend on the basis
            # the eigen-solver picks, issue 27); one eigenvalue: |w_k v_k| itself
            pf = fields_of(np.abs(np.sum(V[:, idx] * W[idx, :].T, axis=1)) if len(idx) > 1 else part[:, idx[0]])
            dominant = dominant_of(pf)
            pf_kind = {}
            if is_zero:
                kinds = [zero_kinds.pop(0) if zero_kinds else "integrator" for _ in idx]
                if zero_part and zero_part["n_zero"] == len(idx):
                    pf_mean, pf_rest = fields_of(zero_part["mean"]), fields_of(zero_part["rest"])
                    pf_kind = {k: (pf_mean if k == "mean-pressure" else pf_rest) for k in set(kinds)}
            else:
                kinds = [self._kind(pf, pair)] * len(idx)
            shape = self._shape(V[:, idx]) if kinds[0].startswith("rigid") else ""
            for k, i in zip(kinds, idx):
                l = complex(lam[i])
                if is_zero:
                    l = 0j
                elif pair and l.imag < 0:
                    l = l.conjugate()
                rows.append(dict(
                    eigenvalue=l, freq_hz=abs(l) / (2 * np.pi), damped_hz=abs(l.imag) / (2 * np.pi),
                    zeta=float("nan") if is_zero else -l.real / abs(l),
                    tau_s=float("inf") if is_zero else (float("nan") if pair else 1.0 / abs(l.real)),
                    pair=bool(pair), kind=k, participation=pf_kind.get(k, pf),
                    dominant={"frozen": ["x_pos", "x_pos_dot"], "pressure": press,
                              "mean-pressure": press}.get(
                                  k, dominant_of(pf_kind[k]) if k in pf_kind else dominant),
                    cluster=ci, shape=shape))
        rows.sort(key=lambda r: (r["freq_hz"], r["kind"], r["cluster"]))
        return rows

    def _pressure_index(self):
        """Indices of the chamber-pressure states (empty without a per-leg layout)."""
        fields = self.state_fields
        if not fields:
            return np.zeros(0, int)
        return np.array([k for k in range(self.n_states) if fields[k % len(fields)] in PRESSURE_FIELDS], int)

    def _mean_pressure_space(self, zero_col):
        """(count, basis) of the pressure-only right null vectors of A that are not single zero
        columns (those are 'pressure' or 'frozen' states): combinations of chamber pressures
        that change no derivative, e.g. p_p and p_n raised together in the two-chamber model.
        Numerically: singular values of A's nominal-scaled pressure columns below 1e-7 of the
        largest (the difference-quotient entries are accurate to ~1e-9 of their row)."""
        P = self._pressure_index()
        P = P[~zero_col[P]] if len(P) else P
        if len(P) == 0:
            return 0, None
        tx = self.state_nominals if self.state_nominals is not None else np.ones(self.n_states)
        As = self.A[:, P] * tx[P][None, :] / tx[:, None]
        _, sv, vh = np.linalg.svd(As)            # n rows >= len(P) columns: len(sv) = len(P)
        null = sv <= 1e-7 * max(sv.max(), 1e-300)
        k = int(np.sum(null))
        if k == 0:
            return 0, None
        R = np.zeros((self.n_states, k))
        R[P] = vh[null].T                          # orthonormal in nominal-scaled variables
        return k, R

    def _zero_participation(self, lam, V, zero_tol, Rm):
        """Participation (per state, summed) of the mean-pressure modes and of the rest of the
        zero eigenspace, with the zero eigenvectors replaced by the mean-pressure basis Rm and its
        orthogonal complement within the zero eigenspace (nominal-scaled)."""
        iz = np.flatnonzero(np.abs(lam) <= zero_tol)
        if len(iz) <= Rm.shape[1]:
            return {}
        tx = self.state_nominals if self.state_nominals is not None else np.ones(self.n_states)
        Vz = V[:, iz] / tx[:, None]                # scaled coordinates
        Qz, _ = np.linalg.qr(np.real_if_close(Vz))
        comp = Qz - Rm @ (Rm.T @ Qz)               # off the mean-pressure directions
        U, _, _ = np.linalg.svd(comp, full_matrices=False)
        Rr = U[:, :len(iz) - Rm.shape[1]]
        Vn = V.copy()
        Vn[:, iz] = np.hstack([Rm, Rr]) * tx[:, None]
        Wn = np.linalg.inv(Vn)
        part = np.abs(Wn.T * Vn)
        k = Rm.shape[1]
        return {"mean": part[:, iz[:k]].sum(axis=1), "rest": part[:, iz[k:]].sum(axis=1),
                "n_zero": len(iz)}

    def _kind(self, pf, pair):
        if not pf:
            return "other"
        pres = sum(pf[f] for f in self.pressure_fields)
        pist = pf["x_pos"] + pf["x_pos_dot"]
        plat = pf["d"] + pf["d_dot"]
        if pres > 0.6:
            return "pressure"
        if plat > pist:
            return "rigid-air" if pres >= 0.1 else "rigid-rod"
        return "piston"

    def _shape(self, Vc):
        """Pose components of a cluster of rigid-body modes (rotations weighted by r_B): the
        diagonal of the orthogonal projector onto the cluster's pose subspace, the span of
        d(pose)/d(leg lengths) applied to the leg-length part of its eigenvectors. A repeated
        eigenvalue (the symmetric pairs) has an eigenspace but no preferred basis, and LAPACK's
        basis differs between machines; the projector is the subspace's alone (issue 27: the
        earlier sum of each eigenvector's normalised weights was not, and labelled one double mode
        'y+x+roll' on one machine and 'y+x+roll+pitch' on another). For one eigenvector it is the
        same |q|^2/|q|^2 as before. Labels: the components whose weight's square root is at least
        0.1 of the largest, by weight, equal weights (to 1e-6: a symmetric pair weighs x and y,
        pitch and roll alike, equal but for rounding) in the order x, y, z, yaw, pitch, roll."""
        fields = self.state_fields
        if self.P_pose_d is None or not fields or "d" not in fields:
            return ""
        nf, jd = len(fields), fields.index("d")
        r = float(self.parameters.get("r_B", 0.3))
        scale = np.array([1, 1, 1, r, r, r])
        Q = np.column_stack([scale * (self.P_pose_d @ Vc[:, k].reshape(N_LEGS, nf)[:, jd])
                             for k in range(Vc.shape[1])])
        if not np.any(Q):
            return ""
        U, s, _ = np.linalg.svd(Q, full_matrices=False)
        rank = int(np.sum(s > 1e-8 * s[0]))
        w = np.sum(np.abs(U[:, :rank]) ** 2, axis=1)   # diag of U U^H, the projector
        labels = ("x", "y", "z", "yaw", "pitch", "roll")
        amp = np.sqrt(w) / np.sqrt(w.max())
        order = sorted(range(6), key=lambda k: (-round(float(amp[k]), 6), k))
        return "+".join(labels[k] for k in order if amp[k] >= 0.1)

    def modes_table(self, fmt="text"):
        """The modal table (fmt 'text', 'markdown' or 'rows'): one line per group of repeated
        eigenvalues (the count includes both members of a complex pair)."""
        merged = []
        for r in self.modes():
            if merged and merged[-1]["cluster"] == r["cluster"] and merged[-1]["kind"] == r["kind"]:
                merged[-1]["count"] += 1
                continue
            merged.append(dict(r, count=1))
        if fmt == "rows":
            return merged
        md = fmt == "markdown"
        head = ["#", "eigenvalue [1/s]", "f_n [Hz]", "zeta", "kind", "dominant states", "shape"]
        lines = []
        if md:
            lines.append("| " + " | ".join(head) + " |")
            lines.append("|" + "---|" * len(head))
        else:
            lines.append(f"{'#':>3}  {'eigenvalue [1/s]':>22}  {'f_n [Hz]':>9}  {'zeta':>6}  "
                         f"{'kind':<46}  {'dominant states':<24}  shape")
        for r in merged:
            lam = r["eigenvalue"]
            if r["kind"] in ("integrator", "pressure", "mean-pressure", "frozen") and lam == 0:
                ev = "0"
            elif r["pair"]:
                ev = f"{lam.real:.4g} ± {abs(lam.imag):.4g}j"
            else:
                ev = f"{lam.real:.4g}"
            cnt = r["count"] * (2 if r["pair"] else 1)
            zs = "-" if np.isnan(r["zeta"]) else f"{r['zeta']:.3f}"
            if r["kind"] == "pressure" and lam == 0:
                kind = f"pressure integrator (valve -> {', '.join(self.pressure_fields)} only)"
            else:
                kind = KIND_TEXT[r["kind"]] + ("" if r["pair"] or lam == 0 else " (real)")
            cells = [str(cnt), ev, f"{r['freq_hz']:.3f}", zs, kind, ", ".join(r["dominant"]), r["shape"]]
            if md:
                lines.append("| " + " | ".join(cells) + " |")
            else:
                lines.append(f"{cells[0]:>3}  {cells[1]:>22}  {cells[2]:>9}  {cells[3]:>6}  "
                             f"{cells[4]:<46}  {cells[5]:<24}  {cells[6]}")
        return "\n".join(lines)

    def ranks(self, inputs=None, outputs=None, rtol=1e-10):
        """Controllability and observability ranks by the modal (PBH eigenvector) test in
        nominal-scaled variables.  For each group of repeated eigenvalues with left eigenvectors
        W_c and right eigenvectors V_c (orthonormalised), rank(W_c^H B) modes are controllable and
        rank(C V_c) observable; a singular value below rtol * ||B|| (rtol * ||C||) counts as zero.
        Structural zeros (a stuck piston) are exact zeros; the smallest non-zero modal index of
        the model is returned too ('ctrb_margin', 'obsv_margin', relative), to show how far the
        weakest mode is from the threshold.  (Krylov ranks of [B, AB, ..., A^29 B] are useless
        here: the eigenvalues span 0 .. 3e4 1/s.)  inputs/outputs: names or patterns (default:
        all inputs, the model's outputs)."""
        m = self.subsystem(inputs, outputs) if (inputs is not None or outputs is not None) else self
        A, B, C, _ = m.scaled()
        n = A.shape[0]
        lam, V = np.linalg.eig(A)
        W = np.linalg.inv(V)
        nb, nc = np.linalg.norm(B, 2), np.linalg.norm(C, 2)
        ctrb = obsv = 0
        mc = mo = np.inf
        for idx in _clusters(lam):
            Qr, _ = np.linalg.qr(V[:, idx])
            Ql, _ = np.linalg.qr(W[idx].conj().T)
            sc = np.linalg.svd(Ql.conj().T @ B, compute_uv=False) / max(nb, 1e-300)
            so = np.linalg.svd(C @ Qr, compute_uv=False) / max(nc, 1e-300)
            ctrb += int(np.sum(sc > rtol))
            obsv += int(np.sum(so > rtol))
            if np.any(sc > rtol):
                mc = min(mc, float(sc[sc > rtol].min()))
            if np.any(so > rtol):
                mo = min(mo, float(so[so > rtol].min()))
        return dict(n=n, controllable=ctrb, observable=obsv, inputs=list(m.input_names),
                    outputs=list(m.output_names), ctrb_margin=mc, obsv_margin=mo, rtol=rtol)

    def summary(self):
        lines = [f"linear model of {Path(self.fmu).name or 'the FMU'}: {self.n_states} states, "
                 f"{len(self.input_names)} inputs, {len(self.output_names)} outputs, friction={self.friction!r}",
                 "  operating point: pose0 = (" + ", ".join(f"{v:.6g}" for v in self.pose0) + ") m/rad, "
                 + ("u0 = 0" if not np.any(self.u0) else
                    "u0 = {" + ", ".join(f"{n}: {v:g}" for n, v in zip(self.input_names, self.u0) if v) + "}"),
                 f"  equilibrium: {'yes' if self.is_equilibrium else 'NO'} "
                 f"(max |der(x)|/nominal = {self.equilibrium_residual:.3g} 1/s)"]
        if not self.is_equilibrium:
            lines.append("  (not an equilibrium: the matrices are the Jacobians at this point; "
                         "d(dx)/dt = dx0 + A dx + B du)")
        if self.joints_in_contact:
            lines.append("  joints on their stops (their contact stiffness k_joint is in A): "
                         + ", ".join(self.joints_in_contact))
        return "\n".join(lines)


def zoh(A, B, ts):
    """Exact zero-order-hold discretisation: (Ad, Bd) = (e^(A ts), int_0^ts e^(A s) ds B)."""
    from scipy.linalg import expm
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A * ts
    M[:n, n:] = B * ts
    E = expm(M)
    return E[:n, :n], E[:n, n:]


# --------------------------------------------------------------------------- linearisation
def _open_me(fmu_path, start_values, inputs0, instance_name="linearize"):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    tmp = tempfile.mkdtemp(prefix="sp_lin_")
    extract(str(fmu_path), tmp)
    md = read_model_description(tmp)
    messages = []

    def log(env, instance, status, category, message):
        messages.append((int(status), category.decode(), message.decode()))

    logger = fmi2CallbackLoggerTYPE(log)
    cb = fmi2CallbackFunctions()
    cb.logger = logger
    f = FMU2Model(guid=md.guid, unzipDirectory=tmp, modelIdentifier=md.modelExchange.modelIdentifier,
                  instanceName=instance_name)
    f.instantiate(callbacks=cb, loggingOn=False)
    f._sp_keep = (logger, cb, messages, tmp)   # keep the ctypes callbacks alive
    vars_ = {v.name: v for v in md.modelVariables}
    try:
        f.setupExperiment(startTime=0.0)
        reals = {k: v for k, v in start_values.items() if vars_[k].type == "Real"}
        ints = {k: v for k, v in start_values.items() if vars_[k].type == "Integer"}
        unknown = [k for k in start_values if k not in vars_ or vars_[k].causality != "parameter"]
        if unknown:
            raise KeyError(f"not parameters of the FMU: {unknown}")
        if reals:
            f.setReal([vars_[k].valueReference for k in reals], [float(v) for v in reals.values()])
        if ints:
            f.setInteger([vars_[k].valueReference for k in ints], [int(v) for v in ints.values()])
        f.enterInitializationMode()
        if inputs0:
            f.setReal([vars_[k].valueReference for k in inputs0], [float(v) for v in inputs0.values()])
        f.exitInitializationMode()
        more = True
        while more:
            more, *_ = f.newDiscreteStates()
        f.enterContinuousTimeMode()
    except Exception as e:
        text = "; ".join(m[2] for m in messages if m[0] != 0)
        _close_me(f)
        raise RuntimeError(f"the FMU could not be initialised at this operating point: {e}"
                           + (f" ({text})" if text else "")) from e
    return f, md, vars_


def _close_me(f):
    try:
        release_instance(f)
    finally:
        shutil.rmtree(f._sp_keep[3], ignore_errors=True)


def jacobians(fmu, md, knowns, unknowns):
    """d(unknowns)/d(knowns) of a live FMU instance (fmpy FMU2Model or FMU2Slave), one
    fmi2GetDirectionalDerivative per known with a unit seed.  Names -> value references via md."""
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ku = [vr[n] for n in unknowns]
    J = np.empty((len(unknowns), len(knowns)))
    for j, n in enumerate(knowns):
        J[:, j] = fmu.getDirectionalDerivative(ku, [vr[n]], [1.0])
    return J


def _build(fmu, md, vars_, outputs, friction, fmu_path):
    deriv_vars = [u.variable for u in md.derivatives]
    state_vars = [v.derivative for v in deriv_vars]
    snames = [v.name for v in state_vars]
    real_outputs = [v.name for v in md.modelVariables
                    if v.causality == "output" and v.type == "Real"]
    out_universe = real_outputs + snames + [v.name for v in deriv_vars]
    onames = _expand(outputs, out_universe, "Real output, state or derivative")
    inames = list(INPUT_NAMES)
    knowns = snames + inames
    unknowns = [v.name for v in deriv_vars] + onames
    J = jacobians(fmu, md, knowns, unknowns)
    n, m = len(snames), len(inames)
    A, B = J[:n, :n], J[:n, n:]
    C, D = J[n:, :n], J[n:, n:]
    # d(pose)/d(leg lengths) for the mode shapes
    P = jacobians(fmu, md, [f"leg[{i}].d" for i in range(1, 7)], POSE_OUTPUTS)
    x0 = np.array(fmu.getReal([vars_[s].valueReference for s in snames]))
    dx0 = np.array(fmu.getReal([v.valueReference for v in deriv_vars]))
    u0 = np.array(fmu.getReal([vars_[k].valueReference for k in inames]))
    y0 = np.array(fmu.getReal([vars_[k].valueReference for k in onames]))
    pose0 = np.array(fmu.getReal([vars_[f"pose0.{k}"].valueReference for k in POSE_NAMES]))

    def nominal(v):
        return float(v.nominal) if v.nominal is not None else None

    def out_nominal(name):
        v = vars_[name]
        if v.nominal is not None:
            return float(v.nominal)
        if v.derivative is not None and v.derivative.nominal is not None:
            return float(v.derivative.nominal)        # der(x): nominal of x per second
        unit = v.unit or ""
        return {"m": 0.1, "rad": 0.1, "m/s": 0.1, "rad/s": 0.1, "N": 100.0, "Pa": 1e5}.get(unit, 1.0)

    units = lambda names: [vars_[k].unit or "" for k in names]  # noqa: E731
    par = {v.name: (float(fmu.getReal([v.valueReference])[0]) if v.type == "Real"
                    else int(fmu.getInteger([v.valueReference])[0]))
           for v in md.modelVariables if v.causality == "parameter"}
    # the joints on their stops: a stop's moment is > 0 only in contact (docs/model.md 6.1); at rest
    # (an equilibrium) it is the spring's, k_joint times the excess angle
    contact = []
    if par.get("jointModel", 1) == 2:
        for i in range(1, 7):
            for J in ("A", "B"):
                n = f"leg[{i}].M_{J}"
                if n in vars_ and fmu.getReal([vars_[n].valueReference])[0] > 0:
                    contact.append(f"leg[{i}].{J}")
    return LinearModel(A=A, B=B, C=C, D=D, state_names=snames, input_names=inames, output_names=onames,
                       state_units=units(snames), input_units=units(inames), output_units=units(onames),
                       x0=x0, u0=u0, y0=y0, dx0=dx0, pose0=pose0, friction=friction, parameters=par,
                       state_nominals=np.array([nominal(vars_[s]) or 1.0 for s in snames]),
                       input_nominals=np.array([nominal(vars_[k]) or 1.0 for k in inames]),
                       output_nominals=np.array([out_nominal(k) for k in onames]),
                       P_pose_d=P, fmu=str(fmu_path), joints_in_contact=contact)


def linearize(pose0=None, inputs=None, friction="slip", outputs=None, params=None, state=None,
              fmu_path=None, plant=None):
    """Linearise the FMU at an operating point; returns a LinearModel.

    pose0    platform pose (x, y, z, alpha, beta, gamma) [m, rad] (sequence or dict by name) at
             which the FMU initialises in static equilibrium; default the FMU's pose0.* parameters.
    inputs   dict of input values at the operating point: F_ext[1..3], M_ext[1..3] (the FMU's
             equilibrium accounts for the wrench present at initialisation) and u[1..6] (a
             non-zero valve voltage is NOT an equilibrium: the pistons move; the matrices are then
             the Jacobians at that instant and LinearModel.dx0 != 0).
    friction 'slip' (default; the sliding regime: frictionModel 1, F_c0 = F_s0 = 0, friction =
             b v exactly), 'stuck' (frictionModel 2 at rest: pistons frozen), 'smooth'
             (frictionModel 1, default parameters), or None (no preset; use params).
    outputs  names or patterns of Real outputs, states or derivatives for C and D
             (default: leg[1..6].d and pose.*).
    params   further parameter values {name: value}, e.g. {'k_rod': 0, 'c_rod': 0} (the rod
             decoupled, for the paper's separate models) or {'m': 60}; applied after the friction
             preset (setting frictionModel/F_c0/F_s0 together with a preset is an error).
    state    optional state values in the FMU's order (LinearModel.state_names: the default FMU's
             30 of docs/model.md s. 9, the two-chamber FMU's 36 of s. 8.5) replacing the initial
             equilibrium after initialisation: linearise about any point (the discrete modes stay
             those of the initialisation; with friction='stuck' all pistons remain stuck).
    fmu_path the FMU file (default: that of ``plant``).
    plant    'default' (StewartPneumatic.fmu, FMU_PATH) or 'two' (StewartPneumaticTwoChamber.fmu,
             docs/model.md 8.5: p_p, p_n per leg instead of p_d, 36 states), found by
             stewartpneumatic.plant.plant_fmu; give either plant or fmu_path.  Everything else
             (inputs, parameters, outputs, friction presets) is the same for both.
    """
    if plant is not None and fmu_path is not None:
        raise ValueError("give plant or fmu_path, not both")
    if fmu_path is None:
        fmu_path = plant_fmu(plant if plant is not None else "default")
    params = dict(params or {})
    if friction is not None:
        if friction not in FRICTION_PRESETS:
            raise ValueError(f"friction must be one of {sorted(FRICTION_PRESETS)} or None, got {friction!r}")
        clash = set(FRICTION_PRESETS[friction]) & set(params)
        if clash:
            raise ValueError(f"friction={friction!r} sets {sorted(FRICTION_PRESETS[friction])}; "
                             f"use friction=None to set {sorted(clash)} yourself")
        start = {**FRICTION_PRESETS[friction], **params}
    else:
        start = params
    if pose0 is not None:
        if isinstance(pose0, dict):
            start.update({f"pose0.{k}": float(v) for k, v in pose0.items()})
        else:
            pose0 = list(pose0)
            if len(pose0) != 6:
                raise ValueError("pose0 must have 6 entries (x, y, z, alpha, beta, gamma)")
            start.update({f"pose0.{k}": float(v) for k, v in zip(POSE_NAMES, pose0)})
    inputs = dict(inputs or {})
    bad = [k for k in inputs if k not in INPUT_NAMES]
    if bad:
        raise KeyError(f"not inputs of the FMU: {bad} (inputs: {INPUT_NAMES})")
    f, md, vars_ = _open_me(fmu_path, start, inputs)
    try:
        if state is not None:
            x = np.asarray(state, float)
            if x.shape != (md.numberOfContinuousStates,):
                raise ValueError(f"state must have {md.numberOfContinuousStates} entries")
            f.setContinuousStates((ctypes.c_double * len(x))(*x), len(x))
        return _build(f, md, vars_, outputs if outputs is not None else DEFAULT_OUTPUTS, friction, fmu_path)
    finally:
        _close_me(f)


def linearize_plant(plant, outputs=None, label=None):
    """Linearise a live stewartpneumatic.Plant / CSPlant at its current state, inputs and discrete
    modes (e.g. along a trajectory, for gain scheduling)."""
    vars_ = {v.name: v for v in plant.md.modelVariables}
    return _build(plant.fmu, plant.md, vars_, outputs if outputs is not None else DEFAULT_OUTPUTS,
                  label, getattr(plant, "fmu_path", ""))
