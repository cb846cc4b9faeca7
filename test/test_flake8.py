# Copyright 2025 auv_smc_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

import json
from pathlib import Path
import subprocess
import sys

# The linter this test runs in a child interpreter: imported here too, so that a venv without
# it fails at collection (and package.xml's test_depend on it is seen as used).
import ament_flake8.main  # noqa: F401
import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
# colcon workspaces laid in the source tree (`colcon build` run at the root) hold copies.
WORKSPACE_DIRS = ['build', 'install', 'log']


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    # ament_flake8 walks the working directory to exclude dot and underscore folders (.venv,
    # .git): run it from the package root, whatever directory pytest was started in. In a
    # fresh interpreter: flake8 forks a pool of checkers, and a fork of this process, whose
    # earlier tests started DDS and numba's worker threads, deadlocked in the child (CI hung).
    code = ('import json, sys; from ament_flake8.main import main_with_errors; '
            'rc, errors = main_with_errors(argv=sys.argv[1:]); '
            'print(json.dumps([rc, errors]))')
    proc = subprocess.run([sys.executable, '-c', code, str(PACKAGE_ROOT), '--exclude',
                           *WORKSPACE_DIRS], cwd=PACKAGE_ROOT, capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rc, errors = json.loads(proc.stdout.strip().splitlines()[-1])
    assert rc == 0, \
        'Found %d code style errors / warnings:\n' % len(errors) + \
        '\n'.join(errors)
