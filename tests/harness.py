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


class Instance:
    """One ME instance: messages (status, category, text) are collected in .messages."""

    def __init__(self, fmu_path, name="sp", logging_on=False):
        self.dir, self.md = _unzip(fmu_path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages = []

        def log(env, instance, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self._logger = fmi2CallbackLoggerTYPE(log)  # keep a reference alive
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._logger
        self.fmu = FMU2Model(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        self.nx = self.md.numberOfContinuousStates

    # -- helpers --------------------------------------------------------------------------
    def set(self, **values):
        names = [k.replace("__", ".") for k in values]
        self.fmu.setReal([self.vr[n] for n in names], list(values.values()))

    def set_named(self, values: dict):
        self.fmu.setReal([self.vr[n] for n in values], list(values.values()))

    def get(self, *names):
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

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

    def texts(self):
        return [m[2] for m in self.messages]

    def free(self):
        # Only the instance: fmpy's freeLibrary passes the 64-bit dlopen handle through an
        # untyped ctypes call, which can unload the library under other live instances.
        self.fmu.freeInstance()
