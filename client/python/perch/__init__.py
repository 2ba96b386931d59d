"""Perch from Python: perching simulations, Monte Carlo landing envelopes and calibration
against launcher trials, on the same C++ code as the ``perch`` command line.

    import perch
    r = perch.simulate(surface="vertical", vn=1.4, vt=0.3, trace=True)
    r.outcome, r.latch_time_s, r.trace.to_dataframe()
    env = perch.run("client/examples/fig9-configurations.yaml", threads=2)
    env.cells            # envelope.csv as a DataFrame
    env.plot()           # Fig. 9
    perch.params("foam") # parameters with unit, range, default and meaning
    perch.effects()      # the effect library: parameters, units, ranges, meaning

Units are SI throughout (m/s, N, s), angles in degrees; figure names carry their unit
(``latch_time_s``, ``peak_rebound_force_n``). Errors raise :class:`InputError` (bad input,
the command line's message with file:line) or :class:`PerchError`.
"""

from .errors import InputError, PerchError  # first: _perch raises them
from . import _perch
from .simulation import SimulationResult, Trace, simulate, FIGURE_UNITS, TRACE_UNITS
from .parameters import effects, params
from .envelopes import Comparison, Envelope, Progress, load_sweep, read_envelope, run
from .calibration import CalibrationResult, calibrate, read_trials, synth
from .client import Client

__version__ = _perch.version
#: The commit this build was made from, and its SUNDIALS.
git_commit = _perch.git_commit
sundials = _perch.sundials
#: Outcome names, in envelope.csv's column order.
OUTCOMES = tuple(_perch.outcomes)

__all__ = [
    "simulate", "SimulationResult", "Trace", "params", "effects", "run", "load_sweep", "Envelope",
    "Comparison", "Progress", "read_envelope", "synth", "calibrate", "read_trials",
    "CalibrationResult", "Client", "InputError", "PerchError", "OUTCOMES",
    "FIGURE_UNITS", "TRACE_UNITS",
]
