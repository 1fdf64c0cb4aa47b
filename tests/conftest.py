"""Test-session set-up: nothing the tests run may write into the repository."""

import os
import shutil
import tempfile

_HYPOTHESIS_HOME = tempfile.mkdtemp(prefix="pacing-hypothesis-")
_CACHE = tempfile.mkdtemp(prefix="pacing-cache-")
# compiled NLPs (pacing.nlp_cache) go to an empty cache of the session, never the user's;
# set here, before any test, so that subprocesses (the CLI, sweep workers) inherit it
os.environ["PACING_CACHE_DIR"] = _CACHE

try:
    from hypothesis import configuration
except ImportError:  # hypothesis comes with the test extra; without it there is nothing to move
    pass
else:
    # hypothesis keeps caches in ./.hypothesis by default, the repository's root here
    configuration.set_hypothesis_home_dir(_HYPOTHESIS_HOME)


def pytest_unconfigure(config):
    shutil.rmtree(_HYPOTHESIS_HOME, ignore_errors=True)
    shutil.rmtree(_CACHE, ignore_errors=True)
