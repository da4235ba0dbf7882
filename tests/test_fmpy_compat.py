"""stewartpneumatic.fmpy_compat: after fmpy.simulate_fmu(logger=...), fmpy's native logger proxy
must forward the messages of FMUs on fmpy's default callbacks to fmpy's default printer again, not
to the (by then freed) callback of that call. Run in a subprocess: with fmpy 0.3.32 the same script
without the reset ("noreset") dies with SIGSEGV in the FMU's first log message."""
import subprocess
import sys
import textwrap

from conftest import ROOT

SCRIPT = textwrap.dedent('''
    import gc, sys
    sys.path.insert(0, {root!r})
    from fmpy import simulate_fmu, read_model_description, extract
    from fmpy.fmi2 import FMU2Slave
    from stewartpneumatic.fmpy_compat import reset_fmpy_logger_proxy
    fmu = {fmu!r}
    captured = []
    keep = lambda c, i, s, cat, m: captured.append(m.decode())  # alive: shows where messages go
    simulate_fmu(fmu, stop_time=0.002, logger=keep)
    if sys.argv[1] == "reset":
        reset_fmpy_logger_proxy()
    gc.collect()
    md = read_model_description(fmu)
    vr = {{v.name: v.valueReference for v in md.modelVariables}}
    d = extract(fmu)
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="after")
    s.instantiate(loggingOn=True)   # fmpy's default callbacks
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode(); s.exitInitializationMode()
    try:
        s.setReal([vr["u[1]"]], [float("nan")])   # refused, and logged
    except Exception:
        pass
    sys.stdout.flush()
    print("CAPTURED", len([m for m in captured if "not finite" in m or "NaN" in m or "nan" in m]))
''')


def test_messages_reach_fmpys_printer_after_reset(fmu_path):
    script = SCRIPT.format(root=str(ROOT), fmu=str(fmu_path))
    r = subprocess.run([sys.executable, "-c", script, "reset"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    out = r.stdout
    # fmpy's printLogMessage prints "[ERROR] <message>": the refusal of the NaN input is there ...
    refusal = [line for line in out.splitlines() if line.startswith("[ERROR]")]
    assert refusal and "u[1]" in refusal[0], out[-2000:]
    # ... and not in the callback of the earlier simulate_fmu call
    assert "CAPTURED 0" in out, out[-2000:]
