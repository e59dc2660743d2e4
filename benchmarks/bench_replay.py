"""Replay animation build benchmark; see ``frictionlab.benchmarks.replay``."""

import sys

from frictionlab.benchmarks.replay import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
