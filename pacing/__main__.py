"""``python -m pacing``: the ``pacing`` command."""

import os
import sys

if __name__ == "__main__":
    try:
        from pacing.cli import console
    except KeyboardInterrupt:  # Ctrl-C before the command's own error boundary is loaded
        print("pacing: interrupted", file=sys.stderr, flush=True)
        os._exit(130)
    console()
