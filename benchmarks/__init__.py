"""The project's benchmarks and data tools: ``python -m benchmarks --help`` lists them all.

Five entry points by domain (:mod:`benchmarks.bie_bench`, :mod:`benchmarks.slit_bench`,
:mod:`benchmarks.suspension_bench`, :mod:`benchmarks.hmc_bench`, :mod:`benchmarks.data_tools`),
one dispatcher (:mod:`benchmarks.__main__`) and the provenance sidecars every command writes
(:mod:`benchmarks._harness`).  Nothing outside this folder imports it: the tests run the
commands as subprocesses.
"""
