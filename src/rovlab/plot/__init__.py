"""Every figure of rovlab.

Each function draws into the ``ax`` (or ``fig``) it is given, or into a new
`matplotlib.figure.Figure` when that is None, and returns the figure; none calls ``plt.show()``
or changes matplotlib's backend (see `rovlab.plot._figure`).
"""

from rovlab.plot._figure import axes_or_new, new_figure, save_figure, save_plot, subplots
from rovlab.plot.coupling import (plot_gain_maps, plot_nyquist_array, plot_step_array, plot_vs_frequency,
                                  write_coupling_figures)
from rovlab.plot.results import (plot_linear_vs_nonlinear, plot_states, plot_tether_drift, plot_thrust,
                                 plot_thruster_responses)
from rovlab.plot.robust import (plot_current_sweep, plot_mu, plot_pole_zero, plot_sensitivities, plot_weights,
                                write_robust_figures)
from rovlab.plot.sweep import plot_sweep

__all__ = ["axes_or_new", "new_figure", "save_figure", "save_plot", "subplots", "plot_gain_maps", "plot_nyquist_array",
           "plot_step_array", "plot_vs_frequency", "write_coupling_figures", "plot_linear_vs_nonlinear",
           "plot_states", "plot_tether_drift", "plot_thrust", "plot_thruster_responses", "plot_current_sweep",
           "plot_mu", "plot_pole_zero", "plot_sensitivities", "plot_weights", "write_robust_figures", "plot_sweep"]
