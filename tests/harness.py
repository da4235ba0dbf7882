"""Drive the FMU through fmpy's low-level FMU2Model API, capturing every logged message."""
import shutil
import tempfile
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

__all__ = ["Instance", "FMICallException", "state_names"]

_unzipped = {}


def _unzip(fmu_path):
    key = str(fmu_path)
    if key not in _unzipped:
        d = tempfile.mkdtemp(prefix="sp_fmu_")
        extract(str(fmu_path), d)
        _unzipped[key] = (d, read_model_description(d))
    return _unzipped[key]


def state_names(md):
    return [d.variable.derivative.name for d in md.derivatives]


class _Base:
    """Unzipped FMU, value references by name, and the logger's messages (status, category,
    text) collected in .messages."""

    def _open(self, fmu_path):
        self.dir, self.md = _unzip(fmu_path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages = []

        def log(env, instance, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self._logger = fmi2CallbackLoggerTYPE(log)  # keep a reference alive
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._logger

    def set_named(self, values: dict):
        self.fmu.setReal([self.vr[n] for n in values], [float(v) for v in values.values()])

    def get(self, *names):
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def texts(self):
        return [m[2] for m in self.messages]

    def free(self):
        # Only the instance: fmpy's freeLibrary passes the 64-bit dlopen handle through an
        # untyped ctypes call, which can unload the library under other live instances.
        self.fmu.freeInstance()


class Instance(_Base):
    """One ME instance."""

    def __init__(self, fmu_path, name="sp", logging_on=False):
        self._open(fmu_path)
        self.fmu = FMU2Model(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        self.nx = self.md.numberOfContinuousStates

    def initialize(self, params=None, inputs=None):
        self.fmu.setupExperiment(startTime=0.0)
        if params:
            self.set_named(params)
        self.fmu.enterInitializationMode()
        if inputs:
            self.set_named(inputs)
        self.fmu.exitInitializationMode()
        self.fmu.newDiscreteStates()
        self.fmu.enterContinuousTimeMode()

    def states(self):
        import ctypes
        x = (ctypes.c_double * self.nx)()
        self.fmu.fmi2GetContinuousStates(self.fmu.component, x, self.nx)
        return np.array(x)

    def set_states(self, x):
        import ctypes
        arr = (ctypes.c_double * self.nx)(*x)
        self.fmu.fmi2SetContinuousStates(self.fmu.component, arr, self.nx)

    def derivatives(self):
        import ctypes
        dx = (ctypes.c_double * self.nx)()
        self.fmu.fmi2GetDerivatives(self.fmu.component, dx, self.nx)
        return np.array(dx)



INPUT_NAMES = ([f"u[{i}]" for i in range(1, 7)] + [f"F_ext[{k}]" for k in (1, 2, 3)]
               + [f"M_ext[{k}]" for k in (1, 2, 3)])


def held_input_signal(t, inputs, names=INPUT_NAMES):
    """fmpy input table that holds row k of ``inputs`` (len(t) x len(names)) on [t_k, t_k+1).

    Where row k differs from row k-1 the time t_k appears twice (old row, then new row), which
    fmpy treats as an input event: it stops CVODE there, applies the new value and restarts the
    integration. Without that, fmpy's CVODE may already have stepped past t_k with the old value
    (it only re-applies inputs at output points), which shifts a step by up to one internal step."""
    t = np.asarray(t, float)
    inputs = np.asarray(inputs, float)
    change = np.flatnonzero(np.any(inputs[1:] != inputs[:-1], axis=1)) + 1
    idx_t = np.sort(np.concatenate([np.arange(len(t)), change]))
    idx_u = idx_t.copy()
    # the first of each doubled time point carries the previous row
    first = np.flatnonzero(np.r_[False, idx_t[1:] == idx_t[:-1]]) - 1
    idx_u[first] -= 1
    sig = np.zeros(len(idx_t), dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    sig["time"] = t[idx_t]
    for j, n in enumerate(names):
        sig[n] = inputs[idx_u, j]
    return sig


class CSInstance(_Base):
    """One Co-Simulation instance (fmpy FMU2Slave), messages collected like Instance."""

    def __init__(self, fmu_path, name="cs", logging_on=False):
        from fmpy.fmi2 import FMU2Slave
        self._open(fmu_path)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        self.time = 0.0

    def initialize(self, params=None, inputs=None, int_params=None):
        self.fmu.setupExperiment(startTime=0.0)
        if int_params:
            self.fmu.setInteger([self.vr[k] for k in int_params], list(int_params.values()))
        if params:
            self.set_named(params)
        self.fmu.enterInitializationMode()
        if inputs:
            self.set_named(inputs)
        self.fmu.exitInitializationMode()

    def step(self, h):
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h
