"""The closed loop as an SSP 1.0 archive (amfmu.ssp) and in third-party co-simulation engines
(amfmu.engines): the archive validates against the SSP 1.0 schemas that FMPy ships; the
nominal 20 s run completes in OSP libcosim and in ecos and tracks x_ed (reference.py); FMPy's
simulate_ssp runs it too (the start-up hold). Each engine runs in its own process. A missing
engine package fails its test with the install instructions."""
import zipfile

import pytest
from lxml import etree

from amfmu import engines, interface, reference, ssp
from conftest import FMU_DIR, build_fmu

EE_ERROR_TARGET_M = 1e-4  # 0.1 mm over t in [2, 20] s
T_END = 20.0
STEP = 1e-3


@pytest.fixture(scope="module")
def fmu_dir():
    # the FMUs of this checkout (an incremental build: quick when nothing changed)
    for model in ssp.COMPONENTS.values():
        build_fmu(model)
    return FMU_DIR


@pytest.fixture(scope="module")
def nominal_ssp(fmu_dir, tmp_path_factory):
    return ssp.write_ssp(tmp_path_factory.mktemp("ssp") / "nominal.ssp", fmu_dir, step=STEP, t_end=T_END)


def ns(tag):
    p, n = tag.split(":")
    return f"{{{ssp.NS[p]}}}{n}"


def test_ssp_validates_against_the_ssp_1_0_schema(nominal_ssp, fmu_dir):
    assert ssp.validate(nominal_ssp) == []
    from fmpy.ssp.ssd import read_ssd
    read_ssd(str(nominal_ssp), validate=True)  # FMPy's own reader validates too
    with zipfile.ZipFile(nominal_ssp) as z:
        assert sorted(z.namelist()) == ["SystemStructure.ssd", "resources/AerialManipulatorController.fmu",
                                        "resources/AerialManipulatorPlant.fmu"]
    root = ssp.read_ssd(nominal_ssp).getroot()
    assert root.get("version") == "1.0"
    de = root.find("ssd:DefaultExperiment", ssp.NS)
    assert float(de.get("startTime")) == 0.0 and float(de.get("stopTime")) == T_END
    comps = {c.get("name"): c for c in root.iterfind("ssd:System/ssd:Elements/ssd:Component", ssp.NS)}
    assert set(comps) == {"plant", "controller"}
    kinds = {(c, con.get("name")): con.get("kind")
             for c, e in comps.items() for con in e.iterfind("ssd:Connectors/ssd:Connector", ssp.NS)}
    assert all(e.find(f"ssd:Connectors/ssd:Connector[@name='{n}']/ssc:Real", ssp.NS) is not None
               for e in comps.values() for n in [k[1] for k in kinds if k[0] == e.get("name")])
    conns = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", ssp.NS)}
    # the closed loop by name, from the modelDescriptions: the plant feeds every controller
    # input, and the controller's outputs that are plant inputs are the commands
    md = {c: interface.model_variables(fmu_dir / f"{m}.fmu") for c, m in interface.COMPONENTS.items()}
    inputs = {c: {n for n, v in vs.items() if v.causality == "input"} for c, vs in md.items()}
    outputs = {c: {n for n, v in vs.items() if v.causality == "output"} for c, vs in md.items()}
    state, commands = inputs["controller"], outputs["controller"] & inputs["plant"]
    assert state <= outputs["plant"] and len(state) == 32 and len(commands) == 11 and "thrust" in commands
    expected = {("plant", n, "controller", n) for n in state} | {("controller", n, "plant", n) for n in commands}
    assert conns == expected
    for a, n, b, _ in expected:
        assert kinds[(a, n)] == "output" and kinds[(b, n)] == "input"
    # the plant's wrench inputs stay at their start values: not connected
    assert ("plant", "base.force[1]") not in kinds


def test_ssp_parameter_bindings_validate_and_are_checked(fmu_dir, tmp_path):
    plant = {"q0[1]": -0.4, "gyroscope.enabled": True, "robotDescription": ""}
    ctl = {"kR": 300.0, "saturate": False, "reference.center[3]": 1.5}
    path = ssp.write_ssp(tmp_path / "p.ssp", fmu_dir, plant_params=plant, controller_params=ctl)
    assert ssp.validate(path) == []
    sets = ssp.parameter_sets(path)
    assert sets["plant"] == {"q0[1]": ("Real", "-0.4"), "gyroscope.enabled": ("Boolean", "true"),
                             "robotDescription": ("String", "")}
    assert sets["controller"]["saturate"] == ("Boolean", "false")
    assert engines.reference_parameters(path)["reference.center[3]"] == 1.5
    with pytest.raises(ValueError, match="no variable 'kRR'"):
        ssp.write_ssp(tmp_path / "bad.ssp", fmu_dir, controller_params={"kRR": 1.0})
    with pytest.raises(ValueError, match="not a parameter"):
        ssp.write_ssp(tmp_path / "bad.ssp", fmu_dir, plant_params={"thrust": 1.0})
    with pytest.raises(ValueError, match="not a bool"):
        ssp.write_ssp(tmp_path / "bad.ssp", fmu_dir, controller_params={"saturate": 1})


def test_the_validation_is_not_vacuous(nominal_ssp, tmp_path):
    doc = ssp.read_ssd(nominal_ssp)
    con = doc.getroot().find(".//ssd:Connector", ssp.NS)
    del con.attrib["kind"]
    etree.SubElement(con, ns("ssc:Real"))  # a second type element
    bad = tmp_path / "SystemStructure.ssd"
    doc.write(str(bad))
    errors = ssp.validate(bad)
    assert any("kind" in e for e in errors) and len(errors) >= 2, errors


def run_engine(engine, path, t_end=T_END):
    try:
        return engines.run(engine, path, step=STEP, t_end=t_end, isolated=True)
    except engines.EngineUnavailable as e:
        missing = str(e)
    pytest.fail(f"{engine} is not available: {missing}", pytrace=False)


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_nominal_closed_loop_in_engine(engine, nominal_ssp, fmu_dir):
    r = run_engine(engine, nominal_ssp)
    print(r.summary())
    # the error is taken against x_ed with the controller FMU's own reference.* defaults
    assert r.ref_params == reference.parameters(fmu_dir / f"{interface.CONTROLLER}.fmu")
    assert r.completed, f"{engine}: stopped at t = {r.t_last} s: {r.error}\n{r.log[-2000:]}"
    assert r.t.size == round(T_END / STEP) and r.t[0] == pytest.approx(STEP) and r.t_last == pytest.approx(T_END)
    assert r.ee.shape == (r.t.size, 3) and r.q.shape == (r.t.size, 7)
    assert 500.0 < r.thrust[-1] < 700.0  # hovering, about 54.8 kg * g
    err = r.ee_error_max_m
    assert err <= EE_ERROR_TARGET_M, (f"{engine}: ee_error_max_m = {err:.3e} m over t in [2, 20] s "
                                      f"(target {EE_ERROR_TARGET_M:g} m), wall {r.wall_time:.2f} s")


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_engine_applies_the_ssp_parameter_bindings(engine, fmu_dir, tmp_path):
    default_q1 = float(interface.model_variables(fmu_dir / f"{interface.PLANT}.fmu")["q0[1]"].start)
    q1 = default_q1 + 0.05
    path = ssp.write_ssp(tmp_path / "q0.ssp", fmu_dir, plant_params={"q0[1]": q1})
    r = run_engine(engine, path, t_end=0.01)
    assert r.completed, r.error
    assert r.q[0, 0] == pytest.approx(q1, abs=1e-3)


def test_an_fmu_error_is_reported_by_every_engine(nominal_ssp, tmp_path):
    # base.R[1,1] reaches the controller multiplied by 0: not a rotation, which the controller
    # rejects with fmi2Error. libcosim stops; ecos ignores status codes and goes on, the
    # wrapper reports the FMU's error from ecos's debug log.
    doc = ssp.read_ssd(nominal_ssp)
    con = next(c for c in doc.getroot().iterfind(".//ssd:Connection", ssp.NS) if c.get("endConnector") == "base.R[1,1]")
    etree.SubElement(con, ns("ssc:LinearTransformation"), factor="0", offset="0")
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(nominal_ssp) as zi, zipfile.ZipFile(broken, "w") as zo:
        for name in zi.namelist():
            data = etree.tostring(doc, xml_declaration=True, encoding="UTF-8") if name == "SystemStructure.ssd" else zi.read(name)
            zo.writestr(name, data)
    assert ssp.validate(broken) == []
    for engine in ("libcosim", "ecos"):
        r = run_engine(engine, broken, t_end=0.5)
        assert not r.completed and "base.R" in r.error, (engine, r.summary())


def test_fmpy_simulate_ssp_runs_the_nominal_system(nominal_ssp):
    # simulate_ssp sets every connector to 0 before the first exchange: the controller's
    # first outputs after a step answer 32 zeros. Its start-up hold (startup.holdSteps = 1)
    # lets the start state stand in for them, with a warning, until the plant's state arrives.
    r = run_engine("fmpy", nominal_ssp)
    print(r.summary())
    assert r.completed, f"simulate_ssp stopped at t = {r.t_last} s: {r.error}\n{r.log[-2000:]}"
    assert r.ee_error_max_m <= EE_ERROR_TARGET_M, r.summary()
    assert "base.R is not a rotation matrix" in r.log and "stands in" in r.log, r.log[-2000:]
