"""Where the plant and the controller read their robot from (fmuResourceLocation, on Linux;
the Windows forms are unit-tested in fmi-export/src/uri.rs and run under wine in
tests/wine): the bundled URDF of the folder the importer gives, in any file-URI form, read
from that file; a location that is given but lacks the URDF is fmi2Error naming the path,
never a fallback; the compiled-in copy only when no location is given, and the log says so."""
import ctypes as C
import shutil
import urllib.parse
from pathlib import Path

import pytest

from conftest import build_fmu
from fmi2raw import CS, ERROR, OK, WARNING, Fmu

URDF = "aerial_manipulator.urdf"
# what each FMU logs at fmi2ExitInitializationMode about its robot (category logEvents)
ROBOT_LOG = {"AerialManipulatorPlant": "robot '", "AerialManipulatorController": "controller for '"}


@pytest.fixture(scope="module", params=sorted(ROBOT_LOG))
def fmu(request):
    return Fmu(build_fmu(request.param))


def start(fmu, location):
    """Instantiate (logging on) with this fmuResourceLocation (None: NULL), initialize;
    returns the fmi2ExitInitializationMode status and the log of this instance."""
    fmu.log.clear()
    loc = location.encode() if location is not None else None
    c = fmu.lib.fmi2Instantiate(b"res", CS, fmu.guid.encode(), loc, C.byref(fmu.callbacks), 0, 1)
    assert c
    fmu.enter_init(c)
    status = fmu.lib.fmi2ExitInitializationMode(c)
    fmu.lib.fmi2FreeInstance(c)
    return status, list(fmu.log)


def robot_line(fmu, log):
    lines = [m for (_, s, _, m) in log if s == OK and m.startswith(ROBOT_LOG[fmu.identifier])]
    assert len(lines) == 1, log
    return lines[0]


def copy_resources(fmu, dest):
    shutil.copytree(fmu.dir / "resources", dest)
    return dest


@pytest.mark.parametrize("form", ["file:///", "file:/", "file://localhost/", "file://LOCALHOST/", "plain"])
def test_every_file_uri_form_loads_the_bundled_urdf_from_the_given_folder(fmu, tmp_path, form):
    res = copy_resources(fmu, tmp_path / "a folder with spaces" / "résources")
    quoted = urllib.parse.quote(str(res))  # %20 and UTF-8 percent-encoded
    location = str(res) if form == "plain" else form + quoted.lstrip("/")
    status, log = start(fmu, location)
    assert status in (OK, WARNING), log
    assert f" from {res / URDF}" in robot_line(fmu, log)


def test_the_urdf_is_read_from_the_resources_folder(fmu, tmp_path):
    """The file is read, not only named: a heavier helicopter in the folder's URDF shows."""
    res = copy_resources(fmu, tmp_path / "resources")
    text = (res / URDF).read_text()
    assert '<mass value="37.6"/>' in text
    (res / URDF).write_text(text.replace('<mass value="37.6"/>', '<mass value="47.6"/>', 1))
    status, log = start(fmu, res.as_uri())
    assert status in (OK, WARNING), log
    assert "total mass 64.8" in robot_line(fmu, log)
    status, log = start(fmu, (fmu.dir / "resources").as_uri())
    assert "total mass 54.8" in robot_line(fmu, log)


@pytest.mark.parametrize("case", ["no urdf", "no folder", "urdf is a folder"])
def test_a_given_location_without_a_readable_urdf_is_an_error_naming_the_path(fmu, tmp_path, case):
    res = tmp_path / "res dir"
    if case != "no folder":
        res.mkdir()
    if case == "urdf is a folder":
        (res / URDF).mkdir()
    status, log = start(fmu, res.as_uri())
    assert status == ERROR, log
    errors = [m for (_, s, _, m) in log if s == ERROR]
    assert any(str(res / URDF) in m and "cannot be read" in m and "robotDescription" in m for m in errors), errors
    assert not any(m.startswith(ROBOT_LOG[fmu.identifier]) for (_, _, _, m) in log), "no robot may be built"


def test_a_location_that_is_not_a_local_file_uri_is_an_error(fmu):
    status, log = start(fmu, "http://example.com/fmu/resources")
    assert status == ERROR, log
    warnings = [m for (_, s, _, m) in log if s == WARNING]
    assert any("unsupported URI scheme 'http:'" in m for m in warnings), log
    errors = [m for (_, s, _, m) in log if s == ERROR]
    assert any("http://example.com/fmu/resources" in m and URDF in m for m in errors), errors


@pytest.mark.parametrize("location", [None, ""])
def test_no_location_uses_the_compiled_in_urdf_and_says_so(fmu, location):
    status, log = start(fmu, location)
    assert status in (OK, WARNING), log
    line = robot_line(fmu, log)
    assert "compiled-in" in line and "no fmuResourceLocation was given" in line, line
    assert "total mass 54.8" in line
    assert any("no fmuResourceLocation given" in m for (_, _, _, m) in log), log


def test_fmi2raw_default_location_is_the_unpacked_resources(fmu):
    """What every other test here instantiates with (fmi2raw: the unpacked FMU's resources/)."""
    status, log = start(fmu, fmu.resource_uri())
    assert status in (OK, WARNING), log
    assert f" from {Path(fmu.dir) / 'resources' / URDF}" in robot_line(fmu, log)
