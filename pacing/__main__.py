"""``python -m pacing``: the ``pacing`` command."""

import sys

if __name__ == "__main__":
    try:
        from pacing.cli import main
    except KeyboardInterrupt:  # Ctrl-C before the command's own error boundary is loaded
        print("pacing: interrupted", file=sys.stderr)
        sys.exit(130)
    sys.exit(main())
