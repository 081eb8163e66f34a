"""The envelope study: a discretization checked over a grid of trim points of a nonlinear model.

A grid of parameter values or trim conditions of a model file (:func:`grid_points`) ->
the trim and the exact linearization at each point (:func:`operating_point`) -> a sweep
of methods x periods x inputs at each -> the worst case per method and period and the
point giving it, and with a budget the largest T meeting it at every point
(:func:`envelope_study`). The points run as tasks of :mod:`sdpkit.executor` (serially,
on local processes, or on a Dask cluster), resumable from a journal. See docs/envelope.md.
"""

from ._point import MAX_POINTS, OperatingPoint, grid_points, operating_point
from ._study import EnvelopeBudget, EnvelopeRecord, EnvelopeStudy, WorstCase, envelope_study

__all__ = ["MAX_POINTS", "OperatingPoint", "grid_points", "operating_point", "EnvelopeBudget", "EnvelopeRecord",
           "EnvelopeStudy", "WorstCase", "envelope_study"]
