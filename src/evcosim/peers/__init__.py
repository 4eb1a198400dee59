"""Other tools set up to run the same job as evcosim, for benchmarks and cross-checks."""
