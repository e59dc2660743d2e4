"""Simulation throughput and stick-phase creep benchmark; see ``frictionlab.benchmarks.simulate``."""

import sys

from frictionlab.benchmarks.simulate import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
