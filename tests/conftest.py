"""Test-session set-up: nothing the tests run may write into the repository."""

import shutil
import tempfile

_HYPOTHESIS_HOME = tempfile.mkdtemp(prefix="pacing-hypothesis-")

try:
    from hypothesis import configuration
except ImportError:  # hypothesis comes with the test extra; without it there is nothing to move
    pass
else:
    # hypothesis keeps caches in ./.hypothesis by default, the repository's root here
    configuration.set_hypothesis_home_dir(_HYPOTHESIS_HOME)


def pytest_unconfigure(config):
    shutil.rmtree(_HYPOTHESIS_HOME, ignore_errors=True)
