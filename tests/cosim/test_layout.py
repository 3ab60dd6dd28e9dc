"""The layering the package promises (docs/architecture.md): studies apart from the core."""

import subprocess
import sys

RUN_AND_READ = """
import sys
import cosim
from cosim.cli import main
from cosim.cases import resolve
from cosim.scene import to_toml
scene = resolve('case2', 'quick', ['scene.end_time=0.01'])
open('s.toml', 'w').write(to_toml(scene))
assert main(['plan', 's.toml']) == 0
assert main(['run', 's.toml', '--out', 'r.h5', '--quiet']) == 0
run = cosim.open_run('r.h5')
run.frame(0.0); run.body('b0'); run.contacts(0.01)
print(sorted(m for m in sys.modules if m.startswith('cosim.studies')))
"""


def test_a_run_plan_and_read_never_import_the_studies(tmp_path):
    out = subprocess.run([sys.executable, "-c", RUN_AND_READ], capture_output=True, text=True,
                         check=True, cwd=tmp_path)
    assert out.stdout.strip().splitlines()[-1] == "[]"
