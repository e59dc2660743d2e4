"""Largest-weight search benchmark; see ``frictionlab.benchmarks.weight_search``."""

import sys

from frictionlab.benchmarks.weight_search import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
