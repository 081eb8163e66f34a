"""Figures of the LTI workbench (matplotlib). Computation never lives here: every
function takes results computed by the library and returns a ``matplotlib.figure.Figure``
built without pyplot's global state (nothing is shown or kept unless you ask), in the
one style of :mod:`sdpkit._figstyle`: legends to the right of the axes, notes under them,
axes fitted to the data that carries information, unstable or diverged traces left out
and named. ``fig.savefig("x.png")`` saves it as laid out (docs/plots.md).
"""

from ._frequency import plot_bode, plot_frequency_errors
from ._pzmap import plot_pzmap
from ._responses import plot_periods, plot_responses
from ._sweep import plot_error_vs_period

__all__ = ["plot_bode", "plot_error_vs_period", "plot_frequency_errors", "plot_periods", "plot_pzmap",
           "plot_responses"]
