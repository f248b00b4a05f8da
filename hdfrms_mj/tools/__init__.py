"""Tools built on the plant and the designer models: validation, benchmarks."""
