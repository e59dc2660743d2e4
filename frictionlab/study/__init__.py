"""Design studies: Monte-Carlo friction robustness and weight sweeps, local or on Dask.

A study is a TOML spec (:mod:`frictionlab.study.spec`) expanded into reproducible tasks
(:mod:`frictionlab.study.tasks`), run by a local process pool or a Dask cluster through one code
path (:mod:`frictionlab.study.execute`), written to a Parquet dataset as tasks finish so an
interrupted study resumes (:mod:`frictionlab.study.store`), and summarised
(:mod:`frictionlab.study.summary`).
"""

from frictionlab.study.errors import SpecError, StudyError
from frictionlab.study.spec import StudySpec, load_spec, parse_spec

__all__ = ["SpecError", "StudyError", "StudySpec", "load_spec", "parse_spec"]
