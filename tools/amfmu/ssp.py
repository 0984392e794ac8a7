"""The closed loop as an SSP 1.0 archive: `SystemStructure.ssd` plus both FMUs under
`resources/`, components `plant` and `controller`, connected by variable name both ways.

The connection is derived from the two modelDescriptions, never from value references, by the
function the co-simulation master uses too (interface.connections): every Real output of one
FMU that is a Real input of the other under the same name (plant state -> controller, commands
-> plant). The plant's wrench inputs have no counterpart and stay at their start values.
Parameter overrides become inline SSV parameter sets (ParameterBindings), checked against the
modelDescriptions first (libcosim only logs a warning for an unknown name). The SSD uses the
literal prefixes ssd/ssc/ssv/osp: libcosim and ecos match element names with their prefixes."""
import math
import shutil
import zipfile
from pathlib import Path

from lxml import etree

from .interface import COMPONENTS, FMU_DIR, connections, model_variables

SYSTEM = "AerialManipulator"
PARAMETER_SET = "parameters"  # the name of every inline parameter set (ecos selects sets by name)
# unconnected plant outputs exposed as connectors, so that FMPy's simulate_ssp (which records
# only connectors) reports the end-effector position
OBSERVED = {"plant": [f"ee.position[{k}]" for k in (1, 2, 3)]}

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
OSP_ANNOTATION = "com.opensimulationplatform"


def _q(tag):
    prefix, name = tag.split(":")
    return f"{{{NS[prefix]}}}{name}"


def schema_dir() -> Path:
    """The SSP 1.0 XSDs that FMPy ships (fmpy/ssp/schema)."""
    import fmpy.ssp

    d = Path(fmpy.ssp.__file__).resolve().parent / "schema"
    if not (d / "SystemStructureDescription.xsd").is_file():
        raise FileNotFoundError(f"no SSP schema in {d}")
    return d


def _ssv_value(var, value):
    """(ssv element name, value attribute) of a parameter value, typed by the modelDescription."""
    t = var.type
    if t == "Real":
        x = float(value)
        if not math.isfinite(x):
            raise ValueError(f"parameter '{var.name}' = {value!r}: not a finite number")
        return "Real", repr(x)
    if t in ("Integer", "Enumeration"):
        if isinstance(value, bool) or int(value) != value:
            raise ValueError(f"parameter '{var.name}' = {value!r}: not an integer")
        return ("Integer" if t == "Integer" else "Enumeration"), str(int(value))
    if t == "Boolean":
        if not isinstance(value, bool):
            raise ValueError(f"parameter '{var.name}' = {value!r}: not a bool")
        return "Boolean", "true" if value else "false"
    if t == "String":
        return "String", str(value)
    raise ValueError(f"parameter '{var.name}': unsupported type {t}")


def _parameter_binding(parent, component, variables, params):
    bindings = etree.SubElement(parent, _q("ssd:ParameterBindings"))
    binding = etree.SubElement(bindings, _q("ssd:ParameterBinding"))
    values = etree.SubElement(binding, _q("ssd:ParameterValues"))
    pset = etree.SubElement(values, _q("ssv:ParameterSet"), version="1.0", name=PARAMETER_SET)
    plist = etree.SubElement(pset, _q("ssv:Parameters"))
    for name, value in params.items():
        var = variables.get(name)
        if var is None:
            raise ValueError(f"{component}: no variable '{name}' in {COMPONENTS[component]}.fmu")
        if var.causality != "parameter":
            raise ValueError(f"{component}: '{name}' is not a parameter (causality {var.causality})")
        kind, text = _ssv_value(var, value)
        p = etree.SubElement(plist, _q("ssv:Parameter"), name=name)
        etree.SubElement(p, _q(f"ssv:{kind}"), value=text)


def system_structure(fmu_dir=FMU_DIR, plant_params=None, controller_params=None, step=1e-3, t_end=20.0,
                     observed=None) -> etree._ElementTree:
    """The SystemStructure.ssd document (see write_ssp)."""
    fmu_dir = Path(fmu_dir)
    observed = OBSERVED if observed is None else observed
    variables = {c: model_variables(fmu_dir / f"{m}.fmu") for c, m in COMPONENTS.items()}
    conns = connections(variables["plant"], variables["controller"])
    # connectors: every connected variable on both of its sides, plus the observed outputs
    connectors = {c: {} for c in COMPONENTS}
    for a, b, name in conns:
        connectors[a][name] = "output"
        connectors[b][name] = "input"
    for c, names in observed.items():
        for name in names:
            v = variables[c].get(name)
            if v is None or v.causality != "output" or v.type != "Real":
                raise ValueError(f"{c}: '{name}' is not a Real output of {COMPONENTS[c]}.fmu")
            connectors[c].setdefault(name, "output")
    params = {"plant": plant_params or {}, "controller": controller_params or {}}

    root = etree.Element(_q("ssd:SystemStructureDescription"), nsmap=NS, version="1.0", name=SYSTEM,
                         generationTool="amfmu")
    system = etree.SubElement(root, _q("ssd:System"), name=SYSTEM,
                              description="Aerial manipulator: plant and controller connected by variable name")
    elements = etree.SubElement(system, _q("ssd:Elements"))
    for c, model in COMPONENTS.items():
        comp = etree.SubElement(elements, _q("ssd:Component"), name=c, type="application/x-fmu-sharedlibrary",
                                source=f"resources/{model}.fmu")
        cons = etree.SubElement(comp, _q("ssd:Connectors"))
        # modelDescription order: inputs and outputs as the FMU lists them
        for name in (n for n in variables[c] if n in connectors[c]):
            con = etree.SubElement(cons, _q("ssd:Connector"), name=name, kind=connectors[c][name])
            etree.SubElement(con, _q("ssc:Real"))
        if params[c]:
            _parameter_binding(comp, c, variables[c], params[c])
    cs = etree.SubElement(system, _q("ssd:Connections"))
    for a, b, name in conns:
        etree.SubElement(cs, _q("ssd:Connection"), startElement=a, startConnector=name, endElement=b, endConnector=name)
    de = etree.SubElement(root, _q("ssd:DefaultExperiment"), startTime="0", stopTime=repr(float(t_end)))
    ann = etree.SubElement(etree.SubElement(de, _q("ssd:Annotations")), _q("ssc:Annotation"), type=OSP_ANNOTATION)
    alg = etree.SubElement(ann, _q("osp:Algorithm"))
    etree.SubElement(alg, _q("osp:FixedStepAlgorithm"), baseStepSize=repr(float(step)))
    return etree.ElementTree(root)


def write_ssp(path, fmu_dir=FMU_DIR, plant_params=None, controller_params=None, step=1e-3, t_end=20.0,
              observed=None) -> Path:
    """Writes the SSP archive `path` (SystemStructure.ssd, resources/<model>.fmu) with the FMUs
    of `fmu_dir`. `plant_params` / `controller_params`: {variable name: value} of parameters,
    written as inline SSV parameter sets named PARAMETER_SET. DefaultExperiment 0..t_end, with
    the communication step as OSP's FixedStepAlgorithm annotation (SSP 1.0 has no step
    element). `observed`: {component: [Real output names]} exposed as extra connectors
    (default OBSERVED)."""
    path = Path(path)
    fmu_dir = Path(fmu_dir)
    for model in COMPONENTS.values():
        if not (fmu_dir / f"{model}.fmu").is_file():
            raise FileNotFoundError(f"{fmu_dir / model}.fmu not found (build it with 'cargo run --release -q -p fmu-packager')")
    doc = system_structure(fmu_dir, plant_params, controller_params, step, t_end, observed)
    xml = etree.tostring(doc, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", xml)
        for model in COMPONENTS.values():
            # FMUs are zip archives already: store them as they are
            z.write(fmu_dir / f"{model}.fmu", f"resources/{model}.fmu", compress_type=zipfile.ZIP_STORED)
    shutil.move(tmp, path)
    return path


def read_ssd(path) -> etree._ElementTree:
    """The SystemStructure.ssd of an SSP archive (or an .ssd file)."""
    path = Path(path)
    if path.suffix == ".ssd":
        return etree.parse(str(path))
    with zipfile.ZipFile(path) as z:
        return etree.ElementTree(etree.fromstring(z.read("SystemStructure.ssd")))


def validate(path) -> list:
    """Validation errors of an SSP archive against the SSP 1.0 XSDs that FMPy ships (empty
    when valid): the SSD against SystemStructureDescription.xsd, and every inline
    ssv:ParameterSet against SystemStructureParameterValues.xsd (the 1.0 SSD schema accepts
    ParameterValues content laxly, so it would not check them itself)."""
    d = schema_dir()
    doc = read_ssd(path)
    errors = []
    ssd_schema = etree.XMLSchema(etree.parse(str(d / "SystemStructureDescription.xsd")))
    if not ssd_schema.validate(doc):
        errors += [f"SystemStructure.ssd:{e.line}: {e.message}" for e in ssd_schema.error_log]
    ssv_schema = etree.XMLSchema(etree.parse(str(d / "SystemStructureParameterValues.xsd")))
    for ps in doc.getroot().iterfind(".//ssd:ParameterValues/ssv:ParameterSet", NS):
        if not ssv_schema.validate(etree.ElementTree(ps)):
            errors += [f"SystemStructure.ssd:{e.line} (ParameterSet): {e.message}" for e in ssv_schema.error_log]
    return errors


def parameter_sets(path) -> dict:
    """{component: {parameter name: (ssv type, value text)}} of the inline parameter sets."""
    doc = read_ssd(path)
    out = {}
    for comp in doc.getroot().iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        for p in comp.iterfind("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/ssv:ParameterSet/"
                               "ssv:Parameters/ssv:Parameter", NS):
            typed = p[0]
            out.setdefault(comp.get("name"), {})[p.get("name")] = (etree.QName(typed).localname, typed.get("value"))
    return out
