"""Rig link round trip and loop-lateness benchmark; see ``frictionlab.benchmarks.rig_io``."""

import sys

from frictionlab.benchmarks.rig_io import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
