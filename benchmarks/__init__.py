"""Benchmarks of the chainenv hot path (issue 7): scripts that print tables, not timed tests.

    python -m benchmarks                 # everything, a few minutes
    python -m benchmarks throughput peers parts ablation trials memory   # or some sections

The machine is shared, so every comparison is a ratio of rates measured side by side in the same run, and each
rate is the best of a few interleaved blocks (the block least disturbed by other processes).
"""
