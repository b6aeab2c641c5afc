"""``make perf`` (``python -m benchmark.perf``): the speed and memory benchmarks. The
entry point is :mod:`benchmark.perf.__main__`; :mod:`.training` and :mod:`.a1` hold the
training-throughput and A1 measurements."""
