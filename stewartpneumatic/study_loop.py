"""The closed loop of the studies in C: dist/StewartStudyLoop.fmu (tools/build_system.py), the
reference, controller and plant FMUs in one container with the order of the Python loop
(closed_loop.run_closed_loop: the controller samples d(t_k) and r(t_k), its voltage acts on
[t_k, t_k+1) at once), stepped here 1 ms at a time through the FMI C API with no Python work per
step beyond two calls (fmi2DoStep, and fmi2GetReal writing straight into the record).

    from stewartpneumatic.study_loop import StudyLoop
    with StudyLoop() as loop:
        run = loop.run(5.0, start_values={"m": 75.0})     # a closed_loop.ClosedLoopRun

Parameters: the plant's by their own names (``m``, ``F_c0``, ...; the geometry the controller
shares with the plant, ``r_A``, ``r_B``, ``theta_A``, ``theta_B``, ``d_min``, ``d_max``,
``u_max``, and ``pose0.*``, which the reference shares, are set in all of them, as the Python loop
reads them from the plant); gains as closed_loop.Gains; the reference's own
(``trajectory``, ``step.*``, ...) given as ``reference``.

The record has closed_loop.csv_columns() (row k = t_k: the reference, the pose, the leg
references, the leg lengths, the voltage held on [t_k, t_k+1), the rod forces) plus
``mdot_supply`` and ``leg[i].stuck``: the container's outputs after step k hold u_k and d_ref_k
(the controller's sample k), so those two columns are taken one row later. A run the plant ends
(fmi2Discard, terminated: docs/model.md 11) returns the samples reached, status 'terminated', its
last row whole (the failed step's outputs still hold the controller's last sample): the rows and
the end time of the Python loop.
"""
import ctypes
import shutil
import tempfile
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .closed_loop import N_LEGS, POSE_NAMES, TS, ClosedLoopRun, Gains, csv_columns
from .fmpy_compat import release_instance, reset_fmpy_logger_proxy
from .plant import fmu_error_text

ROOT = Path(__file__).resolve().parents[1]
STUDY_FMU = ROOT / "dist" / "StewartStudyLoop.fmu"
SHARED = (["r_A", "r_B", "theta_A", "theta_B", "d_min", "d_max", "u_max"],
          [f"pose0.{n}" for n in POSE_NAMES])
EXTRA = [f"leg[{i}].{q}" for q in ("p_p", "p_n", "x_pos", "F_fr") for i in range(1, N_LEGS + 1)] + ["mdot_supply"]
BOOLS = [f"leg[{i}].stuck" for i in range(1, N_LEGS + 1)]
_DELAYED = [f"u[{i}]" for i in range(1, N_LEGS + 1)] + [f"d_ref[{i}]" for i in range(1, N_LEGS + 1)]


def plant_binary(fmu):
    """The linux64 binary of a plant FMU (.fmu file or unzipped directory), or None."""
    import zipfile
    fmu = Path(fmu)
    if fmu.is_dir():
        hits = sorted(fmu.glob("binaries/linux64/*.so"))
        return hits[0].read_bytes() if len(hits) == 1 else None
    with zipfile.ZipFile(fmu) as z:
        so = [n for n in z.namelist() if n.startswith("binaries/linux64/") and n.endswith(".so")]
        return z.read(so[0]) if len(so) == 1 else None


def problem(plant_fmu, interface="cs", study_fmu=STUDY_FMU):
    """Why the C loop cannot stand in for the Python loop on this plant ('' if it can): the study
    container must exist, the run be Co-Simulation, and the plant be the one the container embeds
    (the same linux64 binary)."""
    if interface != "cs":
        return "interface 'me' runs the Python loop (the study loop is Co-Simulation)"
    if not Path(study_fmu).exists():
        return f"{study_fmu} does not exist (build_fmu.py builds it)"
    with StudyLoop(study_fmu) as loop:
        b = plant_binary(plant_fmu)
        if b is None or b != loop.embedded_plant_binary():
            return "the plant is not the one the study container embeds (rebuild it with that plant)"
    return ""


class StudyLoop:
    """The study container unzipped once; run() instantiates it per run (a few ms)."""

    def __init__(self, fmu=STUDY_FMU):
        """fmu: the study container, an .fmu or an unzipped directory (left in place)."""
        from fmpy import extract, read_model_description
        self._owns = not Path(fmu).is_dir()
        self._dir = tempfile.mkdtemp(prefix="sp_study_") if self._owns else str(fmu)
        if self._owns:
            extract(str(fmu), self._dir)
        self.md = read_model_description(self._dir)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.columns = csv_columns() + EXTRA
        for c in self.columns[1:] + BOOLS:
            if c not in self.vars:
                raise KeyError(f"{fmu} has no output {c}: rebuild it (tools/build_system.py)")
        self._vr_real = (ctypes.c_uint * (len(self.columns) - 1))(
            *[self.vars[c].valueReference for c in self.columns[1:]])
        self._vr_bool = (ctypes.c_uint * len(BOOLS))(*[self.vars[c].valueReference for c in BOOLS])
        self.u_max = float(self.vars["stewartcontroller.u_max"].start)
        # one logger for every instance, alive as long as this object: the container runtime
        # (fmu-manipulation-toolbox 2.0) keeps a logger past its instance, and a freed one crashes
        # the next instantiation in the process (docs/system.md)
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE
        self._messages = []

        def log(env, instance, status, category, message):
            # (the container runtime's set-up lines are debug messages, tools/build_container_runtime.py,
            # and instances are made with logging off: what comes is the run's)
            self._messages.append((int(status), category.decode(errors="replace"), message.decode(errors="replace")))
        self._logger = fmi2CallbackLoggerTYPE(log)
        self._kept = []      # every callbacks structure an instance was given, alive with this object

    def _point_logger_proxy(self):
        """fmpy formats variadic messages in a native proxy with ONE process-wide pointer to the
        Python logger (stewartpneumatic/fmpy_compat.py): anything else in the process
        (fmpy.simulate_fmu with a logger, fmpy_compat's reset, another StudyLoop) may re-point it,
        and the run's messages would go there.
        So each run points it here (a fresh structure: the proxy replaces the structure's logger by
        itself) and run() resets it to fmpy's permanent printer when it returns."""
        from ctypes import byref
        from fmpy.fmi2 import fmi2CallbackFunctions
        from fmpy.logging import addLoggerProxy
        cb = fmi2CallbackFunctions()
        cb.logger = self._logger
        addLoggerProxy(byref(cb))
        self._kept.append(cb)
        return cb

    def _names(self, start_values, gains, reference):
        """{container parameter: value} of a variant."""
        out = {}
        for k, v in (start_values or {}).items():
            targets = [f"stewartpneumatic.{k}"]
            if k in SHARED[0]:
                targets.append(f"stewartcontroller.{k}")
            if k in SHARED[1]:
                targets.append(f"stewartreference.{k}")
            for t in targets:
                if t not in self.vars:
                    raise KeyError(f"{k}: not a parameter the study loop can set")
                out[t] = v
        for k, v in asdict(gains).items() if gains is not None else ():
            out[f"stewartcontroller.{k}"] = v
        for k, v in (reference or {}).items():
            out[f"stewartreference.{k}"] = v
        return out

    def run(self, duration=5.0, start_values=None, gains=None, reference=None, instance_name="study"):
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi1 import FMICallException
        n = int(round(duration / TS)) + 1
        rec = np.full(n + 1, np.nan, dtype=[(c, np.float64) for c in self.columns + BOOLS])
        c = FMU2Slave(guid=self.md.guid, unzipDirectory=self._dir,
                      modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance_name)
        status, reason, k_done, last_whole = "ok", "", 0, False
        self._messages.clear()
        messages = self._messages
        try:
            c.instantiate(loggingOn=False, callbacks=self._point_logger_proxy())
            c.setupExperiment(startTime=0.0)
            params = self._names(start_values, gains, reference)
            for name, value in params.items():
                v = self.vars[name]
                if v.type == "Integer":
                    c.setInteger([v.valueReference], [int(value)])
                else:
                    c.setReal([v.valueReference], [float(value)])
            try:
                c.enterInitializationMode()
                c.exitInitializationMode()
            except FMICallException as e:
                return ClosedLoopRun(rec[:0][self.columns], list(messages), self.u_max, params, "init_error",
                                     f"{e}{fmu_error_text(messages)}", 0.0)
            do_step, get_real, get_bool = c.dll.fmi2DoStep, c.dll.fmi2GetReal, c.dll.fmi2GetBoolean
            comp, n_real, n_bool = c.component, len(self.columns) - 1, len(BOOLS)
            reals = np.full((n + 1, n_real), np.nan)          # fmi2GetReal writes into its rows
            flags = np.zeros((n + 1, n_bool), dtype=np.int32)
            P_D, P_I = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
            r0, f0 = reals.ctypes.data, flags.ctypes.data
            for k in range(n + 1):
                if k > 0:
                    st = do_step(comp, (k - 1) * TS, TS, 1)
                    if st > 1:
                        status = {2: "terminated", 3: "error", 4: "fatal"}.get(st, "error")
                        reason = f"fmi2DoStep at t = {(k - 1) * TS:.3f} s returned status {st}{fmu_error_text(messages)}"
                        # a plant's clean end (fmi2Discard, terminated): the step that failed had
                        # sampled the controller, whose u and d_ref of the last row the outputs
                        # still hold (FMI 2.0 allows fmi2GetReal after a discarded step), so that
                        # row is kept whole, as in the Python loop; otherwise it is dropped
                        if st == 2 and get_real(comp, self._vr_real, n_real, ctypes.cast(r0 + 8 * n_real * k, P_D)) <= 1:
                            last_whole = True
                        break
                get_real(comp, self._vr_real, n_real, ctypes.cast(r0 + 8 * n_real * k, P_D))
                get_bool(comp, self._vr_bool, n_bool, ctypes.cast(f0 + 4 * n_bool * k, P_I))
                k_done = k + 1
            rec["time"] = np.arange(n + 1) * TS
            for j, name in enumerate(self.columns[1:]):
                rec[name] = reals[:, j]
            for j, name in enumerate(BOOLS):
                rec[name] = flags[:, j]
        finally:
            release_instance(c)
            reset_fmpy_logger_proxy()        # no pointer at this object's logger left behind
        # the controller's sample k is the container's output after step k: one row later
        for name in _DELAYED:
            rec[name][:-1] = rec[name][1:]
        rows = min(k_done, n) if status == "ok" else k_done if last_whole else max(k_done - 1, 0)
        out = rec[:rows]
        return ClosedLoopRun(out, list(messages), self.u_max, params, status, reason, float(out["time"][-1]) if rows else 0.0,
                             extra_columns=EXTRA + BOOLS)

    def embedded_plant_binary(self):
        """The bytes of the plant's linux64 binary inside the container (which plant it runs)."""
        hits = sorted(Path(self._dir, "resources").rglob("binaries/linux64/StewartPneumatic.so"))
        return hits[0].read_bytes() if len(hits) == 1 else b""

    def close(self):
        if self._owns:
            shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
