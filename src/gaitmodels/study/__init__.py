"""Studies at scale: one command runs every per-trial analysis over a data set, resumably, locally or on Dask.

- :mod:`.definition`: the trials (WBDS-layout folder or manifest CSV), analyses and options; tasks keyed by content.
- :mod:`.analyses`: the registry of ``analysis(trial, options) -> dict`` functions (cycles, stiffness, roll factor,
  the four Kelly & Wensing 2024 template fits).
- :mod:`.store`: the SQLite (WAL) results database: task status, metrics, solver statistics, trajectories.
- :mod:`.execution`: :func:`run_study` on a process pool, in-process, or a Dask cluster.
- :mod:`.statistics`: the paper's outlier rule (SPEC_NOTES §3.3 item 12), Wilcoxon and F tests, inclusion map,
  headline percentages.
- :mod:`.synthetic_data`: a small SYNTHETIC data set in the WBDS layout, and :func:`run_synthetic_study` (demo).
"""

from gaitmodels.study.analyses import DEFAULT_ANALYSES, REGISTRY, register_analysis
from gaitmodels.study.definition import StudyDefinition, Task, TrialSpec, load_definition
from gaitmodels.study.execution import RunSummary, run_study
from gaitmodels.study.store import StudyStore

__all__ = ["DEFAULT_ANALYSES", "REGISTRY", "RunSummary", "StudyDefinition", "StudyStore", "Task", "TrialSpec",
           "load_definition", "register_analysis", "run_study"]
