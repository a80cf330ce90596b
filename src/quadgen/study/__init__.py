"""Monte-Carlo studies of closed-loop flights: a study file's flights drawn (each from its own
seed), flown in closed loop in C with each flight reduced to its metrics in the same pass, in
chunks here or on a Dask cluster, and summarized.

    results = quadgen.study.run("examples/hover_study.toml")       # NumPy arrays, a Summary
    results = quadgen.study.run(study, client=dask_client)          # the chunks on a cluster

The file's format: `quadgen.study.spec`; the metrics: `quadgen.control.metrics`; the command:
`quadgen study FILE --out DIR [--workers N | --scheduler ADDRESS] [--resume]`.
"""

from quadgen.study.run import Results, run
from quadgen.study.spec import Study, StudyError, load

__all__ = ["Results", "Study", "StudyError", "load", "run"]
