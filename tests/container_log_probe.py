"""Run the container FMUs given on the command line through fmpy's FMU2Slave with one logger that
records (status, category, message), and print the records as JSON (tests/test_system.py
test_containers_log_only_what_is_wrong runs it in a subprocess: the container runtime keeps a
logger past its instance, so the logger lives as long as the process). Per container three runs:
quiet (logging off, 50 steps of 1 ms), debug (logging on, 50 steps), overload (logging off, -8 kN
on the platform from 0.1 s, which ends the plant at its domain end; up to 600 steps); each with
the status of the step that ended it (0: none did)."""
import json, sys, tempfile
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, calloc, free
from fmpy.fmi1 import FMICallException
from ctypes import byref
from fmpy.logging import addLoggerProxy
out = {}
log = []
def cb(env, inst, status, category, message):
    log.append((int(status), category.decode(), message.decode(errors="replace")))
keep = fmi2CallbackLoggerTYPE(cb)
for path in sys.argv[1:]:
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    d = tempfile.mkdtemp()
    extract(path, d)
    for case in ("quiet", "debug", "overload"):
        log.clear()
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = keep
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
        c = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
        c.instantiate(loggingOn=(case == "debug"), callbacks=callbacks)
        c.setupExperiment(startTime=0.0)
        c.enterInitializationMode(); c.exitInitializationMode()
        st = 0
        for k in range(600 if case == "overload" else 50):
            if case == "overload" and k >= 100:
                c.setReal([vr["F_ext[3]"]], [-8000.0])
            try:
                c.doStep(k * 1e-3, 1e-3)
            except FMICallException as e:
                st = e.status; break
        c.fmi2FreeInstance(c.component)
        out[f"{path}:{case}"] = {"status": st, "log": list(log)}
print(json.dumps(out))
