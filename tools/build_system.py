#!/usr/bin/env python3
"""Build the system-level artefacts around the plant FMU (issue 11):

    dist/StewartController.fmu   the discrete leg controller (controller_src/, FMI 2.0 CS)
    dist/StewartReference.fmu    the reference trajectory ref.*, ref_dot.* for the controller
                                 (trajectory_src/, FMI 2.0 CS; linux64 and win64 binaries when
                                 MinGW-w64 is installed; docs/system.md)
    dist/StewartClosedLoop.ssp   reference + controller + plant as a closed SSP 1.0 system
                                 (SystemStructure.ssd, resources/<component>.ssv, the three FMUs
                                 in resources/)
    dist/StewartClosedLoop.fmu   the same system as one FMU, made by fmu-manipulation-toolbox's
                                 fmucontainer (internal fixed step 1 ms); inputs: the wrench

The SSD is generated from the three modelDescriptions: reference outputs ref.*, ref_dot.* ->
controller inputs, controller outputs u[i] -> plant inputs u[i], plant outputs leg[i].d ->
controller inputs d_meas[i]; every connection between two components, no system connector (a
closed system: what libcosim 0.11.2 requires, and what fmpy's simulate_ssp runs as well); the
plant's wrench F_ext, M_ext keeps its start values. Each component's parameters are bound from its
own .ssv (the controller's gains, the reference's trajectory and amplitude, the plant's m); an OSP
annotation gives libcosim the 1 ms step. Called by build_fmu.py after the plant is built; usable alone:

    .venv/bin/python tools/build_system.py [--plant default|two|PATH.fmu] [--dist dist]
    .venv/bin/python tools/build_system.py --reference-only     (dist/StewartReference.fmu alone)

--plant: the plant FMU, by name (default: dist/StewartPneumatic.fmu, the paper's model; two:
dist/StewartPneumaticTwoChamber.fmu, docs/model.md 8.5; both through
stewartpneumatic.plant.plant_fmu) or by path (default dist/StewartPneumatic.fmu). The plants have
the same inputs and outputs, so the SSD differs only in the plant's file name.
"""
import argparse
import functools
import html
import os
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fmu_sources  # noqa: E402  (tools/: the buildDescription.xml of FMI 3.0 FMUs)

ROOT = Path(__file__).resolve().parents[1]
CTRL_SRC = ROOT / "controller_src"
CONTROLLER_ID = "StewartController"
SYSTEM_NAME = "StewartClosedLoop"
STEP_SIZE = 1e-3  # communication step of the SSP master and the container's internal step [s]
CTRL_SOURCES = [(CTRL_SRC, "model_controller.c"), (ROOT / "fmi", "fmi2_layer.c"), (ROOT / "fmi", "fmu_layer.c"),
                (ROOT / "fmi", "fmu_layer.h"), (ROOT / "fmi", "fmu_model.h"),
                (ROOT / "fmi", "fmi_common.c"), (ROOT / "fmi", "fmi_common.h"),
                (CTRL_SRC, "controller.c"), (CTRL_SRC, "controller.h"),
                (ROOT / "fmu_src", "physics.c"), (ROOT / "fmu_src", "physics.h"),
                (ROOT / "fmu_src", "linalg.c"), (ROOT / "fmu_src", "linalg.h"),
                # physics.c's chamber seam (fmu_src/chamber.h): the default plant's unit, as CMake links it
                (ROOT / "fmu_src", "chamber.h"), (ROOT / "fmu_src" / "chamber_mean", "chamber_layout.h"),
                (ROOT / "fmu_src" / "chamber_mean", "chamber_mean.c")]
SSD_NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
          'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"')
SSV_NS = ('xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
          'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"')
POSE = ("x", "y", "z", "alpha", "beta", "gamma")
# controller parameters written to the .ssv (the tunable gains and the sample time)
SSV_CONTROLLER_PARAMS = ("Ts", "Kp", "Ki", "Kd", "Tf", "Kff", "Tt")


def run(cmd, **kw):
    print("+", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True, **kw)


def fmi_headers_dir() -> Path:
    import fmpy
    return Path(fmpy.__file__).parent / "c-code"


def cmake_exe() -> str:
    return "/usr/bin/cmake" if Path("/usr/bin/cmake").exists() else (shutil.which("cmake") or "cmake")


# CMake options of a platform's build of the controller and the reference (win64: MinGW-w64, as
# build_fmu.py's plant), their binaries' extension and FMI 3.0 platform names
MINGW_CC = "x86_64-w64-mingw32-gcc"
PLATFORM_OPTIONS = {"linux64": ["-DCMAKE_C_COMPILER=gcc"],
                    "win64": ["-DCMAKE_SYSTEM_NAME=Windows", "-DCMAKE_SYSTEM_PROCESSOR=x86_64",
                              f"-DCMAKE_C_COMPILER={MINGW_CC}"]}
BINARY_EXT = {"linux64": ".so", "win64": ".dll"}
FMI3_PLATFORMS = {"linux64": "x86_64-linux", "win64": "x86_64-windows"}


def build_platforms() -> list:
    """linux64, and win64 when MinGW-w64 is installed (as build_fmu.py's default)."""
    return ["linux64"] + (["win64"] if shutil.which(MINGW_CC) else [])


def write_model_files(z, model_id: str, builds: dict, description: Path, sources, vars_header: Path,
                      fmi3: bool) -> None:
    """What the archive of every system FMU holds, into the open zip z: its modelDescription.xml
    (FMI 2.0: description; FMI 3.0: the one generated from it in the linux64 build), a binary per
    platform of builds {platform: build dir}, sources/ (the (dir, file) list sources of the FMI 2.0
    FMU, whose fmi2_layer.c FMI 3.0 replaces by fmi3_layer.c; the generated variable table
    vars_header; FMI 3.0: also fmi3_vars.h and buildDescription.xml)."""
    gen = builds["linux64"] / "generated"
    if fmi3:
        sources = [(d, f.replace("fmi2_layer.c", "fmi3_layer.c")) for d, f in sources]
    if fmi3:
        z.write(gen / "fmi3" / "modelDescription.xml", "modelDescription.xml")
        z.write(gen / "fmi3" / "fmi3_vars.h", "sources/fmi3_vars.h")
        z.writestr("sources/buildDescription.xml",
                   fmu_sources.build_description(model_id, [f for _, f in sources if f.endswith(".c")]))
    else:
        z.write(description, "modelDescription.xml")
    for platform, bdir in builds.items():
        binary = model_id + BINARY_EXT[platform]
        if fmi3:
            z.write(bdir / "fmi3" / binary, f"binaries/{FMI3_PLATFORMS[platform]}/{binary}")
        else:
            z.write(bdir / binary, f"binaries/{platform}/{binary}")
    for d, f in sources:
        z.write(d / f, f"sources/{f}")
    z.write(vars_header, f"sources/{vars_header.name}")


# --------------------------------------------------------------------------- controller FMU
def build_controller(build_dir: Path, sanitize: bool = False, platform: str = "linux64") -> None:
    """controller_src/ into build_dir: <id>.so/.dll (FMI 2.0) and fmi3/<id>.so/.dll; on linux64
    also its C test (sanitize: ASan + UBSan). win64: MinGW-w64, as the reference and the plant."""
    cmake = cmake_exe()
    run([cmake, "-S", CTRL_SRC, "-B", build_dir, "-DCMAKE_BUILD_TYPE=" + ("Debug" if sanitize else "Release"),
         *PLATFORM_OPTIONS[platform], f"-DFMI_HEADERS_DIR={fmi_headers_dir()}",
         f"-DPython3_EXECUTABLE={sys.executable}", "-DCT_SANITIZE=" + ("ON" if sanitize else "OFF"),
         "-DCT_BUILD_TESTS=" + ("ON" if platform == "linux64" else "OFF")])
    run([cmake, "--build", build_dir, "--parallel", str(os.cpu_count() or 2)])


def build_controllers(build_dir: Path, platforms=None) -> dict:
    """The controller for every platform (linux64 in build_dir, win64 in build_dir-win64 when
    MinGW-w64 is installed): {platform: build dir}."""
    builds = {}
    for p in platforms or build_platforms():
        builds[p] = build_dir if p == "linux64" else build_dir.with_name(f"{build_dir.name}-{p}")
        build_controller(builds[p], platform=p)
    return builds


def package_controller(builds, out: Path, fmi3: bool = False) -> None:
    """dist/StewartController.fmu, or with fmi3 dist/fmi3/StewartController.fmu: the same model
    unit behind the FMI 3.0 layer (issue 19: a build line on the shared layers), its
    modelDescription generated from the FMI 2.0 one, sources/ with buildDescription.xml. builds:
    {platform: build dir} (linux64 first: the generated files are taken from it), or the linux64
    build dir alone."""
    builds = builds if isinstance(builds, dict) else {"linux64": builds}
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".fmu.tmp")
    version = "3.0" if fmi3 else "2.0"
    doc = ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>StewartController</title></head><body>"
           "<h1>StewartController</h1><p>Discrete per-leg PID + leg-rate feed-forward controller of the "
           f"StewartPneumatic platform (FMI {version} Co-Simulation). See the StewartPneumatic README, section "
           "'System-level co-simulation'.</p><pre>"
           + html.escape((CTRL_SRC / "controller.h").read_text()) + "</pre></body></html>\n")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        write_model_files(z, CONTROLLER_ID, builds, CTRL_SRC / "modelDescription.xml", CTRL_SOURCES,
                          builds["linux64"] / "generated" / "ct_vars.h", fmi3)
        z.writestr("documentation/index.html", doc)
    tmp.replace(out)
    print(f"wrote {out}")


# --------------------------------------------------------------------------- reference FMU
REF_SRC = ROOT / "trajectory_src"
REFERENCE_ID = "StewartReference"
REF_SOURCES = [(REF_SRC, "model_reference.c"), (REF_SRC, "trajectory.c"), (REF_SRC, "trajectory.h"),
               (ROOT / "fmi", "fmi2_layer.c"), (ROOT / "fmi", "fmu_layer.c"), (ROOT / "fmi", "fmu_layer.h"),
               (ROOT / "fmi", "fmu_model.h"), (ROOT / "fmi", "fmi_common.c"), (ROOT / "fmi", "fmi_common.h")]


def build_reference(build_dir: Path, platform: str = "linux64", sanitize: bool = False) -> None:
    """trajectory_src/ into build_dir: <id>.so/.dll (FMI 2.0) and fmi3/<id>.so/.dll (sanitize:
    ASan + UBSan, linux64). Its libFuzzer harness is built by tests/fuzz/run_fuzz.py --target table."""
    cmake = cmake_exe()
    run([cmake, "-S", REF_SRC, "-B", build_dir,
         "-DCMAKE_BUILD_TYPE=" + ("Debug" if sanitize else "Release"), *PLATFORM_OPTIONS[platform],
         f"-DFMI_HEADERS_DIR={fmi_headers_dir()}", f"-DPython3_EXECUTABLE={sys.executable}",
         "-DTR_SANITIZE=" + ("ON" if sanitize else "OFF")])
    run([cmake, "--build", build_dir, "--parallel", str(os.cpu_count() or 2)])


def package_reference(builds: dict, out: Path, fmi3: bool = False) -> None:
    """dist/StewartReference.fmu, or with fmi3 dist/fmi3/StewartReference.fmu: the model unit
    behind the FMI 2.0 (3.0) layer, builds {platform: build dir} (linux64 first: the generated
    files are taken from it), sources/ (with buildDescription.xml for FMI 3.0), the demo table
    resources/table1.csv."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".fmu.tmp")
    version = "3.0" if fmi3 else "2.0"
    gen = builds["linux64"] / "generated"
    doc = ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>StewartReference</title></head><body>"
           "<h1>StewartReference</h1><p>Reference trajectory (pose ref.* and rate ref_dot.*) of the StewartPneumatic "
           f"platform for the StewartController (FMI {version} Co-Simulation). Parameters, trajectories and the "
           "table format: the StewartPneumatic docs/system.md, 'The reference-trajectory FMU'.</p><pre>"
           + html.escape((REF_SRC / "trajectory.h").read_text()) + "</pre></body></html>\n")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        write_model_files(z, REFERENCE_ID, builds, REF_SRC / "modelDescription.xml", REF_SOURCES, gen / "tr_vars.h",
                          fmi3)
        for f in sorted((REF_SRC / "resources").iterdir()):
            z.write(f, f"resources/{f.name}")
        z.writestr("documentation/index.html", doc)
    tmp.replace(out)
    print(f"wrote {out}")


def build_reference_fmus(dist: Path, build_root: Path, platforms=None) -> Path:
    """Builds and packages dist/StewartReference.fmu and dist/fmi3/StewartReference.fmu; build
    dirs build_root/reference (linux64), build_root/reference-win64. Returns the FMI 2.0 FMU."""
    builds = {}
    for p in platforms or build_platforms():
        builds[p] = build_root / ("reference" if p == "linux64" else f"reference-{p}")
        build_reference(builds[p], p)
    out = dist / f"{REFERENCE_ID}.fmu"
    package_reference(builds, out)
    package_reference(builds, dist / "fmi3" / f"{REFERENCE_ID}.fmu", fmi3=True)
    return out


# --------------------------------------------------------------------------- SSP
def _variables(fmu: Path):
    from fmpy import read_model_description
    md = read_model_description(str(fmu), validate=False)
    return md, {v.name: v for v in md.modelVariables}


OSP_NS = 'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"'
# the parameters each component's .ssv carries (SSP parameter bindings, applied by libcosim and by
# stewartpneumatic.system.ssp_loop for fmpy): the controller's tunable gains and sample time, the
# reference's trajectory and amplitude, the plant's payload (mass m) and integrator (cs.methodNumber, the
# Integer twin of the Enumeration cs.method, which libcosim ignores)
SSV_PARAMS = {"controller": SSV_CONTROLLER_PARAMS, "reference": ("trajectory", "amplitude"),
              "plant": ("m", "cs.methodNumber")}
COMPONENTS = ("reference", "controller", "plant")


def system_interface(plant_fmu: Path, controller_fmu: Path, reference_fmu: Path):
    """The closed system's connections from the three modelDescriptions. Returns (links, recorded,
    wrench, mds): links (start element, start connector, end element, end connector), all between
    components: reference ref.*, ref_dot.* -> controller, controller u[i] -> plant u[i], plant
    leg[i].d -> controller d_meas[i]; recorded: (element, connector) outputs declared for a master
    to record (pose, leg forces and lengths, valve commands); wrench: the plant inputs nothing
    drives (F_ext, M_ext: they keep their start values); mds: element -> modelDescription."""
    pmd, pv = _variables(plant_fmu)
    cmd, cv = _variables(controller_fmu)
    rmd, rv = _variables(reference_fmu)
    links = []
    for v in cmd.modelVariables:  # the reference: every controller input but the measurements
        if v.causality == "input" and not v.name.startswith("d_meas["):
            if v.name not in rv or rv[v.name].causality != "output":
                raise SystemExit(f"build_system.py: the reference FMU has no output {v.name} for the controller")
            links.append(("reference", v.name, "controller", v.name))
    n_legs = sum(1 for n in cv if n.startswith("d_meas["))
    for i in range(1, n_legs + 1):
        for name, var in ((f"u[{i}]", pv), (f"leg[{i}].d", pv), (f"d_meas[{i}]", cv), (f"u[{i}]", cv)):
            if name not in var:
                raise SystemExit(f"build_system.py: {name} missing from a modelDescription")
        if pv[f"u[{i}]"].causality != "input" or cv[f"u[{i}]"].causality != "output":
            raise SystemExit(f"build_system.py: u[{i}] must be a controller output and a plant input")
        links.append(("controller", f"u[{i}]", "plant", f"u[{i}]"))
        links.append(("plant", f"leg[{i}].d", "controller", f"d_meas[{i}]"))
    recorded = ([("plant", f"pose.{n}") for n in POSE] + [("plant", f"leg[{i}].F") for i in range(1, n_legs + 1)]
                + [("plant", f"leg[{i}].d") for i in range(1, n_legs + 1)]
                + [("controller", f"u[{i}]") for i in range(1, n_legs + 1)])
    wrench = [v.name for v in pmd.modelVariables if v.causality == "input" and not v.name.startswith("u[")]
    return links, recorded, wrench, {"reference": rmd, "controller": cmd, "plant": pmd}


def ssd_text(plant_fmu: Path, controller_fmu: Path, reference_fmu: Path) -> str:
    """The SSD: three components, every connection between two of them (no system connectors: the
    system is closed, so any SSP master runs it as it is: libcosim 0.11.2 accepts no system-level
    connection), each component's parameters bound from its own .ssv (libcosim applies
    component-level bindings only), and the OSP annotation that gives libcosim its 1 ms fixed step
    (fmpy ignores it; the SSD stays valid SSP 1.0)."""
    links, recorded, _, mds = system_interface(plant_fmu, controller_fmu, reference_fmu)
    q = quoteattr
    files = {"reference": reference_fmu.name, "controller": controller_fmu.name, "plant": plant_fmu.name}
    conn = {c: [] for c in COMPONENTS}  # connectors of each component, in order, kind
    for se, sc, ee, ec in links:
        conn[se].append((sc, "output"))
        conn[ee].append((ec, "input"))
    for e, c in recorded:
        if (c, "output") not in conn[e]:
            conn[e].append((c, "output"))
    L = ['<?xml version="1.0" encoding="UTF-8"?>',
         f'<ssd:SystemStructureDescription {SSD_NS} {OSP_NS} version="1.0" name="{SYSTEM_NAME}" '
         f'generationTool="StewartPneumatic tools/build_system.py">',
         f'  <ssd:System name="{SYSTEM_NAME}" description="Stewart platform closed loop: the reference trajectory, '
         f'the discrete leg controller and the electro-pneumatic plant">',
         "    <ssd:Elements>"]
    for name in COMPONENTS:
        md = mds[name]
        L.append(f'      <ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" '
                 f'source="resources/{files[name]}" description={q(md.description or "")}>')
        L.append("        <ssd:Connectors>")
        for c, kind in conn[name]:
            L.append(f'          <ssd:Connector name={q(c)} kind="{kind}"><ssc:Real/></ssd:Connector>')
        L += ["        </ssd:Connectors>",
              "        <ssd:ParameterBindings>",
              f'          <ssd:ParameterBinding type="application/x-ssp-parameter-set" '
              f'source="resources/{name}.ssv"/>',
              "        </ssd:ParameterBindings>",
              "      </ssd:Component>"]
    L += ["    </ssd:Elements>", "    <ssd:Connections>"]
    for se, sc, ee, ec in links:
        L.append(f'      <ssd:Connection startElement="{se}" startConnector={q(sc)} endElement="{ee}" endConnector={q(ec)}/>')
    L += ["    </ssd:Connections>", "  </ssd:System>",
          '  <ssd:DefaultExperiment startTime="0.0" stopTime="5.0">',
          "    <ssd:Annotations>",
          '      <ssc:Annotation type="com.opensimulationplatform">',
          f'        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{STEP_SIZE!r}"/></osp:Algorithm>',
          "      </ssc:Annotation>",
          "    </ssd:Annotations>",
          "  </ssd:DefaultExperiment>",
          "</ssd:SystemStructureDescription>", ""]
    return "\n".join(L)


def ssv_text(component: str, fmu: Path) -> str:
    """A component's parameter set: its SSV_PARAMS at the FMU's start values, under the FMU's own
    variable names (what libcosim applies; ssp_loop prefixes them with the component for fmpy)."""
    _, var = _variables(fmu)
    L = ['<?xml version="1.0" encoding="UTF-8"?>',
         f'<ssv:ParameterSet {SSV_NS} version="1.0" name="{component}">',
         "  <ssv:Parameters>"]
    for n in SSV_PARAMS[component]:
        v = var[n]
        value = f'<ssv:Integer value="{int(v.start)}"/>' if v.type == "Integer" else f'<ssv:Real value="{float(v.start)!r}"/>'
        L.append(f'    <ssv:Parameter name={quoteattr(n)}>{value}</ssv:Parameter>')
    L += ["  </ssv:Parameters>", "</ssv:ParameterSet>", ""]
    return "\n".join(L)


def validate_ssd(xml_bytes: bytes, schema="SystemStructureDescription.xsd") -> list:
    """Errors of the SSD (or SSV) against fmpy's copy of the SSP 1.0 schema ([] when valid)."""
    import fmpy.ssp
    from lxml import etree
    schema = etree.XMLSchema(file=str(Path(fmpy.ssp.__file__).parent / "schema" / schema))
    root = etree.fromstring(xml_bytes)
    if schema.validate(root):
        return []
    return [f"line {e.line}: {e.message}" for e in schema.error_log]


def package_ssp(plant_fmu: Path, controller_fmu: Path, reference_fmu: Path, out: Path) -> None:
    ssd = ssd_text(plant_fmu, controller_fmu, reference_fmu).encode()
    fmus = {"reference": reference_fmu, "controller": controller_fmu, "plant": plant_fmu}
    ssvs = {c: ssv_text(c, f).encode() for c, f in fmus.items()}
    errors = validate_ssd(ssd)
    for c, x in ssvs.items():
        errors += [f"{c}.ssv: {e}" for e in validate_ssd(x, "SystemStructureParameterValues.xsd")]
    if errors:
        raise SystemExit("build_system.py: the generated SSD/SSV does not validate against SSP 1.0:\n  "
                         + "\n  ".join(errors))
    tmp = out.with_suffix(".ssp.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        for c, x in ssvs.items():
            z.writestr(f"resources/{c}.ssv", x)
        for f in fmus.values():
            z.write(f, f"resources/{f.name}")
    tmp.replace(out)
    print(f"wrote {out}")


# --------------------------------------------------------------------------- container FMU
STUDY_NAME = "StewartStudyLoop"
# what the study container records: the columns of stewartpneumatic.closed_loop.csv_columns (the
# reference, the controller's leg references and voltages, the plant's pose, legs and forces) and
# what stewartpneumatic.sweep records besides (chamber pressures, pistons, friction, supply flow,
# stuck flags)
STUDY_OUTPUTS = ([("reference", f"ref.{n}") for n in POSE] + [("controller", f"d_ref[{i}]") for i in range(1, 7)]
                 + [("plant", f"pose.{n}") for n in POSE] + [("plant", f"leg[{i}].d") for i in range(1, 7)]
                 + [("controller", f"u[{i}]") for i in range(1, 7)] + [("plant", f"leg[{i}].F") for i in range(1, 7)]
                 + [("plant", f"leg[{i}].{q}") for q in ("p_p", "p_n", "x_pos", "F_fr") for i in range(1, 7)]
                 + [("plant", "mdot_supply")] + [("plant", f"leg[{i}].stuck") for i in range(1, 7)])


def study_parameters(md) -> list:
    """The names of an FMU's parameters (causality parameter), in its modelDescription's order:
    what the study container exposes of each FMU."""
    return [v.name for v in md.modelVariables if v.causality == "parameter"]


def build_study_container(plant_fmu: Path, controller_fmu: Path, reference_fmu: Path, out: Path) -> None:
    """dist/StewartStudyLoop.fmu: the closed loop for studies (stewartpneumatic.study_loop), the
    same FMUs and connections as the SSP but the order of the Python loop that studies have always
    run (examples/default_scenario.py): the controller samples d(t_k) and r(t_k) and its voltage
    acts on [t_k, t_k+1) at once (no sample of delay): fmucontainer's sequential schedule, controller,
    plant, reference. Every parameter of the three FMUs is exposed (<fmu>.<name>, the FMU's file
    name in lower case as fmucontainer's auto_parameter names them: stewartpneumatic.m,
    stewartcontroller.Kp, stewartreference.trajectory, ...), listed one by one (study_parameters):
    auto_parameter would also ask for the FMI 2.0 "array aggregate" c_B that fmucontainer infers
    from c_B[1..3] and then refuses with an ERROR; inputs: the wrench; outputs: STUDY_OUTPUTS (real
    outputs of the container, also where the plant's variable is local, leg[i].x_pos:
    _finish_container). Runtime and modelDescription as build_container's."""
    links, _, wrench, mds = system_interface(plant_fmu, controller_fmu, reference_fmu)
    files = {"reference": reference_fmu.name, "controller": controller_fmu.name, "plant": plant_fmu.name}
    order = ("controller", "plant", "reference")
    desc = {"name": out.name, "step_size": STEP_SIZE, "auto_link": False, "auto_input": False,
            "auto_output": False, "auto_parameter": False, "sequential": True,
            "fmu": [files[c] for c in order],
            "input": [[n, files["plant"], n] for n in wrench]
                     + [[f"{Path(files[c]).stem.lower()}.{n}", files[c], n]
                        for c in order for n in study_parameters(mds[c])],
            "output": [[files[e], c, c] for e, c in STUDY_OUTPUTS],
            "link": [[files[a], b, files[c], d] for a, b, c, d in links]}
    _run_fmucontainer(desc, (reference_fmu, controller_fmu, plant_fmu), out)


def build_container(plant_fmu: Path, controller_fmu: Path, reference_fmu: Path, out: Path, open_leg=None) -> None:
    """The closed loop as one FMU: fmucontainer from a JSON description with the SSP's connections
    (system_interface), internal fixed step STEP_SIZE, the default (parallel, not sequential)
    schedule; the container's inputs are the plant's wrench (F_ext, M_ext, start 0), its outputs
    the recorded pose, leg forces and lengths and valve commands. open_leg (examples/system_test.py's
    sensor-fault variant): the link plant leg[open_leg].d -> controller d_meas[open_leg] is cut and
    d_meas[open_leg] becomes a container input, so the master feeds the measurement itself.
    The SSP itself cannot be the description: a closed system has no connectors to expose."""
    links, recorded, wrench, _ = system_interface(plant_fmu, controller_fmu, reference_fmu)
    files = {"reference": reference_fmu.name, "controller": controller_fmu.name, "plant": plant_fmu.name}
    inputs = [[n, files["plant"], n] for n in wrench]
    if open_leg is not None:
        cut = ("plant", f"leg[{open_leg}].d", "controller", f"d_meas[{open_leg}]")
        links = [lk for lk in links if lk != cut]
        inputs.append([f"d_meas[{open_leg}]", files["controller"], f"d_meas[{open_leg}]"])
    desc = {"name": out.name, "step_size": STEP_SIZE, "auto_link": False, "auto_input": False,
            "auto_output": False, "fmu": [files[c] for c in COMPONENTS], "input": inputs,
            "output": [[files[e], c, c] for e, c in recorded],
            "link": [[files[a], b, files[c], d] for a, b, c, d in links]}
    _run_fmucontainer(desc, (reference_fmu, controller_fmu, plant_fmu), out)


# What fmucontainer (fmu-manipulation-toolbox 2.0) reports as a WARNING for decisions of ours:
# (pattern of the message, why it is planned). They are printed as information with the reason;
# any other WARNING is printed as fmucontainer wrote it, and any other ERROR stops the build.
PLANNED_CONTAINER_MESSAGES = [
    (r"FMU 'StewartPneumatic\w*\.fmu' does not specify preferred step size",
     "the plant's step is the master's (its DefaultExperiment has no stepSize, so that fmpy's "
     "simulate_fmu keeps its default output grid); the container's internal step is 1 ms"),
    (r"Loop of links through the embedded FMU 'StewartController\.fmu'",
     "a closed loop: the controller starts from the plant's initial legs at its first sample"),
    (r"Sequential mode: the order of the configuration does not match the topological order",
     "the study loop runs controller, plant, reference in this order on purpose: the order of the "
     "Python loop the studies have always run (build_study_container)"),
    (r"Output '.*' is not connected",
     "only the listed outputs are exposed"),
]


def container_messages(text: str):
    """fmucontainer's output sorted: (planned, other): planned {reason: count} of the WARNINGs in
    PLANNED_CONTAINER_MESSAGES, other the WARNING and ERROR lines that are not planned."""
    import re
    planned, other = {}, []
    for line in text.splitlines():
        level = line.split("|", 1)[0].strip()
        if level not in ("WARNING", "ERROR"):
            continue
        msg = line.split("|", 1)[1].strip() if "|" in line else line
        for pattern, why in PLANNED_CONTAINER_MESSAGES:
            if level == "WARNING" and re.search(pattern, msg):
                planned[why] = planned.get(why, 0) + 1
                break
        else:
            other.append(line)
    return planned, other


def _run_fmucontainer(desc: dict, fmus, out: Path) -> None:
    """fmucontainer on the JSON description desc with the FMUs fmus; the result finished as we ship
    it (_finish_container) into out. fmucontainer's INFO lines are printed as they are, its
    planned WARNINGs as information with the reason (container_messages), an unplanned WARNING as
    it is, and an ERROR stops the build."""
    import json
    with tempfile.TemporaryDirectory(prefix="sp_container_") as tmp:
        for f in fmus:
            shutil.copy(f, Path(tmp) / f.name)
        (Path(tmp) / "container.json").write_text(json.dumps(desc, indent=1))
        exe = Path(sys.executable).with_name("fmucontainer")
        cmd = [exe if exe.exists() else "fmucontainer", "-container", "container.json", "-fmu-directory", tmp]
        print("+", " ".join(str(c) for c in cmd), flush=True)
        r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
        text = r.stdout + r.stderr
        planned, other = container_messages(text)
        for line in text.splitlines():
            if line.split("|", 1)[0].strip() not in ("WARNING", "ERROR"):
                print("  " + line)
        for why, n in planned.items():
            print(f"  INFO     | planned ({n} message{'s' if n > 1 else ''} of fmucontainer): {why}")
        for line in other:
            print("  " + line)
        errors = [line for line in other if line.split("|", 1)[0].strip() == "ERROR"]
        built = Path(tmp) / out.name
        if r.returncode != 0 or not built.exists() or errors:
            raise SystemExit(f"build_system.py: fmucontainer failed (exit {r.returncode})"
                             + "".join(f"\n  {e}" for e in errors))
        out.parent.mkdir(parents=True, exist_ok=True)
        _finish_container(built, out, container_runtimes())
    print(f"wrote {out}")


@functools.lru_cache(maxsize=None)
def container_runtimes() -> dict:
    """{platform: library} of the container runtime, built once per process
    (tools/build_container_runtime.py) for every platform of build_platforms()."""
    import build_container_runtime
    return {p: build_container_runtime.build(platform=p) for p in build_platforms()}


def _finish_container(src: Path, out: Path, runtimes: dict) -> None:
    """src's container FMU as we ship it:
    (1) its runtimes replaced by runtimes {platform: library}, the ones
    tools/build_container_runtime.py builds from fmu-manipulation-toolbox's sources with our fixes
    (an embedded FMU's fmi2Discard and fmi2Terminated passed on instead of turned into fmi2Error;
    the set-up lines as debug messages and the log category following the status; win64 built
    with MinGW-w64 too);
    (2) in its modelDescription: the ScalarVariable "time" (causality independent, no start)
    removed and the ModelStructure indices renumbered. FMI 2.0 allows that (2.2.7: without an
    independent variable, "time" is implicitly present) and FMI Library (in libcosim,
    OMSimulator) rejects fmucontainer's explicit one ("Start attribute is required for this
    causality, variability and initial combination");
    (3) every variable that ModelStructure/Outputs lists gets causality="output": fmucontainer
    copies the causality of the embedded FMU's variable, so a local one it exposes (the plant's
    state leg[i].x_pos in the study loop) was listed as an output but declared local (fmpy's
    validator and fmutool -check reject that, FMI 2.0 2.2.8);
    (4) the log category Warning declared beside Info and Error (the runtime's categories).
    The runtime does not read the modelDescription."""
    with zipfile.ZipFile(src) as z:
        items = [(i, z.read(i.filename)) for i in z.infolist()]
    replace = {}
    for platform, runtime in runtimes.items():
        ext = BINARY_EXT[platform]
        binary = [i.filename for i, _ in items if i.filename.startswith(f"binaries/{platform}/") and i.filename.endswith(ext)]
        if len(binary) != 1:
            raise SystemExit(f"build_system.py: the container has {len(binary)} {platform} binaries, expected 1")
        replace[binary[0]] = runtime.read_bytes()
    out_tmp = out.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(out_tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for info, data in items:
            if info.filename in replace:
                data = replace[info.filename]
            if info.filename == "modelDescription.xml":
                data = _container_description(data.decode()).encode()
            z.writestr(info, data)
    out_tmp.replace(out)


def _container_description(text: str) -> str:
    """The container's modelDescription with (2)-(4) of _finish_container applied."""
    import re
    variables = re.findall(r"<ScalarVariable\b.*?</ScalarVariable>", text, flags=re.S)
    # (3) the outputs' causality, by 1-based index into ModelVariables
    outputs = re.search(r"<Outputs>(.*?)</Outputs>", text, flags=re.S)
    listed = {int(i) for i in re.findall(r'<Unknown index="(\d+)"', outputs.group(1))} if outputs else set()
    for k in sorted(listed):
        v = variables[k - 1]
        if 'causality="output"' not in v:
            w, n = re.subn(r'\bcausality="\w+"', 'causality="output"', v, count=1)
            if n != 1:
                raise SystemExit(f"build_system.py: the container's output {k} has no causality")
            text = text.replace(v, w, 1)
            variables[k - 1] = w
    # (2) the explicit independent variable "time"
    time_var = [k for k, v in enumerate(variables) if re.search(r'\bname="time"', v)
                and 'causality="independent"' in v]
    if len(time_var) == 1:
        k0 = time_var[0] + 1  # 1-based index of the removed variable
        text = text.replace(variables[time_var[0]], "", 1)

        def renumber(m):
            i = int(m.group(2))
            if i == k0:
                raise SystemExit("build_system.py: the container's ModelStructure refers to time")
            return f'{m.group(1)}"{i - 1 if i > k0 else i}"'
        text = re.sub(r'(<Unknown index=)"(\d+)"', renumber, text)
        text = re.sub(r'(dependencies=)"([\d ]*)"',
                      lambda m: f'{m.group(1)}"' + " ".join(str(int(i) - 1 if int(i) > k0 else int(i))
                                                        for i in m.group(2).split()) + '"', text)
    # (4) the Warning category
    if '<Category name="Warning"' not in text:
        info = re.search(r'<Category name="Info"[^>]*/>', text)
        if not info:
            raise SystemExit("build_system.py: the container's modelDescription has no Info log category")
        text = text.replace(info.group(0), info.group(0) + '<Category name="Warning" description="Warning log '
                            'messages (an embedded FMU\'s warning or clean end)." />', 1)
    return text


def build_all(plant_fmu: Path, dist: Path, build_dir: Path) -> dict:
    """Builds the artefacts (controller, reference, SSP, container); returns their paths and
    build times [s]. The reference's build dirs are next to build_dir (build/reference, ...)."""
    times = {}
    t0 = time.perf_counter()
    builds = build_controllers(build_dir)
    ctrl = dist / f"{CONTROLLER_ID}.fmu"
    package_controller(builds, ctrl)
    package_controller(builds, dist / "fmi3" / f"{CONTROLLER_ID}.fmu", fmi3=True)
    times[ctrl.name] = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = build_reference_fmus(dist, build_dir.parent)
    times[ref.name] = time.perf_counter() - t0
    t0 = time.perf_counter()
    ssp = dist / f"{SYSTEM_NAME}.ssp"
    package_ssp(plant_fmu, ctrl, ref, ssp)
    times[ssp.name] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cont = dist / f"{SYSTEM_NAME}.fmu"
    build_container(plant_fmu, ctrl, ref, cont)
    times[cont.name] = time.perf_counter() - t0
    t0 = time.perf_counter()
    study = dist / f"{STUDY_NAME}.fmu"
    build_study_container(plant_fmu, ctrl, ref, study)
    times[study.name] = time.perf_counter() - t0
    for p in (ctrl, ref, ssp, cont, study):
        print(f"  {p.name}: {p.stat().st_size / 1024:.0f} KiB, built in {times[p.name]:.1f} s")
    return {"controller": ctrl, "reference": ref, "ssp": ssp, "container": cont, "study": study, "times": times}


def plant_path(plant) -> Path:
    """--plant: a plant's name (stewartpneumatic.plant.PLANTS: default, two) or an FMU's path."""
    if str(plant) in ("default", "two"):
        if str(ROOT) not in sys.path:
            sys.path.insert(0, str(ROOT))
        from stewartpneumatic.plant import plant_fmu
        return Path(plant_fmu(str(plant)))
    return Path(plant)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plant", default=str(ROOT / "dist" / "StewartPneumatic.fmu"),
                    help="the plant FMU: default, two (the two-chamber plant) or a path "
                         "(default dist/StewartPneumatic.fmu)")
    ap.add_argument("--dist", type=Path, default=ROOT / "dist")
    ap.add_argument("--build-dir", type=Path, default=ROOT / "build" / "controller")
    ap.add_argument("--reference-only", action="store_true",
                    help="only dist/StewartReference.fmu and dist/fmi3/StewartReference.fmu (no plant needed)")
    a = ap.parse_args(argv)
    if a.reference_only:
        return {"reference": build_reference_fmus(a.dist.resolve(), a.build_dir.resolve().parent)}
    plant = plant_path(a.plant)
    if not plant.exists():
        sys.exit(f"build_system.py: {plant} not found: build the plant first (build_fmu.py)")
    return build_all(plant.resolve(), a.dist.resolve(), a.build_dir.resolve())



def build_fault_container(plant_fmu: Path, controller_fmu: Path, out: Path, open_leg: int,
                          reference_fmu: Path = None) -> None:
    """The sensor-fault variant of the container (examples/system_test.py): build_container with
    the link plant leg[open_leg].d -> controller d_meas[open_leg] cut, d_meas[open_leg] an input."""
    reference_fmu = reference_fmu or controller_fmu.with_name(f"{REFERENCE_ID}.fmu")
    build_container(plant_fmu, controller_fmu, reference_fmu, out, open_leg=open_leg)


if __name__ == "__main__":
    main()
