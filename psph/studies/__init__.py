"""Studies built on the solver: the benchmark (bench.py) and parameter studies."""
