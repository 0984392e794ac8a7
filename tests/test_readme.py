"""The README's FMPy closed loop runs as it is written (from the repository's root, on the FMUs
the packager builds) and tracks: its printed end-effector error after 2 s is below 1 mm, the
initial 2-3 cm error of the hover state (docs/spec/scenario.md) gone."""
import ast
import re
import subprocess
import sys

from amfmu import interface
from conftest import ROOT, build_fmu


def test_the_readme_fmpy_loop_runs_and_tracks():
    for model in interface.COMPONENTS.values():
        build_fmu(model)
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "no python block in the README"
    out = subprocess.run([sys.executable, "-c", blocks[0]], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    err = ast.literal_eval(out.stdout.strip().splitlines()[-1])
    assert len(err) == 3 and max(abs(e) for e in err) < 1e-3, err
