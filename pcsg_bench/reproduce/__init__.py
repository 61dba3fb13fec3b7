"""``pcsg-bench reproduce``: the paper's Tables I–III on this benchmark, one protocol, one command.

:mod:`~pcsg_bench.reproduce.models` lists the trained rows, :mod:`~pcsg_bench.reproduce.paper`
the paper's numbers beside which they are printed.
"""
