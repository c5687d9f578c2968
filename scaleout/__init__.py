"""The package's one job runner: a sweep's independent jobs on local processes or on a Ray cluster.

The sweeps (``generate``, ``evaluate``, ``intent experiments``, ``tune-arbiter``,
``train-assist --seeds``, ``operators report``) hand their jobs to :func:`run_jobs`, which runs them on the backend the
user picked (``--backend local|ray``) and hands each result back to the driver, in the order they
finish. The driver alone writes the output folder, so workers need no shared filesystem; files
the workers need (a model, a trained assist) travel as :class:`FileBundle` values.

This package imports nothing of the project; every other room may import it.
"""

from scaleout.bundles import FileBundle
from scaleout.runner import (
    BACKENDS,
    Backend,
    JobFailure,
    JobsFailedError,
    add_backend_options,
    backend_from_args,
    in_worker,
    run_jobs,
)

__all__ = [
    "BACKENDS",
    "Backend",
    "FileBundle",
    "JobFailure",
    "JobsFailedError",
    "add_backend_options",
    "backend_from_args",
    "in_worker",
    "run_jobs",
]
