"""phongcast's benchmarks: every shading method on the same hit buffers in one run, the
memory floor beside them, sweeps of size, lights, shininess and mesh size, JSON and charts.

Run with `phongcast bench` (this package installs as phongcast.bench); bench/README.md shows
the latest results.
"""
