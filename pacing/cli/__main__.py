"""``python -m pacing.cli``: the ``pacing`` command, as ``python -m pacing``."""

import runpy

if __name__ == "__main__":
    runpy.run_module("pacing", run_name="__main__", alter_sys=True)
