"""Performance benchmarks: each module has ``main(argv) -> int`` (table, or JSON with ``--json``)."""
