"""One perching trajectory: :func:`simulate` and its :class:`SimulationResult`."""

import json
import math

import numpy as np

from . import _perch
from ._common import model_arguments

#: Units of the figures of :attr:`SimulationResult.figures` (as ``perch simulate --json``
#: names them: the suffix is the unit).
FIGURE_UNITS = {
    "touchdown_time_s": "s",
    "latch_time_s": "s",
    "end_time_s": "s",
    "latch_speed_m_s": "m/s",
    "engagement_energy_j": "J",
    "peak_rebound_force_n": "N",
    "max_load_fraction": "1 (pad load / limit surface)",
    "limit_margin": "1 (1 - max load fraction)",
    "max_foam_compression_m": "m",
    "restitution": "1 (vehicle)",
    "wall_restitution": "1 (wall contact)",
    "steps": "integrator steps",
    "rhs_evals": "right-hand-side evaluations",
    "events": "events located",
}

#: Trace columns (client/cli/TRACE_FORMAT.md) and their units.
TRACE_UNITS = {
    "t": "s", "x": "m", "y": "m", "theta": "rad", "vx": "m/s", "vy": "m/s",
    "omega": "rad/s", "phase": "", "collapse_n": "N", "foam1_t": "N", "foam1_n": "N",
    "foam2_t": "N", "foam2_n": "N", "wall_t": "N", "wall_n": "N", "rebound_t": "N",
    "rebound_n": "N", "gravity_t": "N", "gravity_n": "N", "pad_shear": "N",
    "pad_normal": "N", "load_fraction": "1", "sensor_normal": "N", "sensor_shear": "N",
}


class Trace:
    """The 1 kHz trace of a trajectory (plus a sample at every event): time, state, every
    force on the vehicle and what a wall-mounted force/torque sensor reads, in SI units
    in the surface frame (``TRACE_UNITS``; ``client/cli/TRACE_FORMAT.md``).

    ``values`` is one (samples x columns) float64 array filled by the simulator and handed
    to NumPy without a copy; every column attribute (``trace.t``, ``trace.sensor_normal``,
    ...) and :meth:`to_dataframe`'s columns are views into it. ``phase`` is an integer code
    into ``phase_names`` (``approach``, ``engaging``, ``latched``).
    """

    columns = tuple(_perch.trace_columns)
    phase_names = tuple(_perch.phase_names)

    def __init__(self, values):
        self.values = values
        self.values.flags.writeable = False

    def __len__(self):
        return self.values.shape[0]

    def __getattr__(self, name):
        try:
            i = Trace.columns.index(name)
        except ValueError:
            raise AttributeError(name) from None
        return self.values[:, i]

    def __dir__(self):
        return list(super().__dir__()) + list(Trace.columns)

    def to_dataframe(self):
        """The trace as a pandas DataFrame (columns as in the trace CSV of ``perch simulate
        --trace``; ``phase`` categorical). The numeric columns share memory with
        ``values``."""
        import pandas as pd

        columns = {name: self.values[:, i] for i, name in enumerate(Trace.columns)}
        columns["phase"] = pd.Categorical.from_codes(columns["phase"].astype(np.int8),
                                                     categories=list(Trace.phase_names))
        return pd.DataFrame(columns, copy=False)

    def __repr__(self):
        if len(self) == 0:
            return "<perch.Trace: empty>"
        return (f"<perch.Trace: {len(self)} samples, t = 0 .. {1e3 * self.t[-1]:.1f} ms, "
                f"peak sensor normal {self.sensor_normal.max():.2f} N>")


class SimulationResult:
    """The outcome of one trajectory and the figures ``perch simulate --json`` prints.

    Attributes:
        outcome: ``success``, ``no_latch``, ``jam``, ``pad_failure``, ``slip`` or
            ``solver_error`` (a failed perch is a result, not an exception).
        message: the simulator's explanation of the outcome.
        figures: dict of figures, the key's suffix is its unit (``FIGURE_UNITS``); NaN
            where a figure does not apply (no latch time without a latch).
        scenario: the touchdown conditions (surface angle deg, v_n and v_t m/s, pitch deg,
            pitch rate deg/s).
        gripper: the gripper preset.
        trace: a :class:`Trace` with ``simulate(..., trace=True)``, else None.
        json: the whole ``perch simulate --json`` document (dict).
    """

    def __init__(self, document, trace):
        self.json = document
        self.outcome = document["outcome"]
        self.message = document["message"]
        self.figures = {k: (math.nan if v is None else v) for k, v in document["figures"].items()}
        self.scenario = document["scenario"]
        self.gripper = document["gripper"]
        self.trace = trace

    @property
    def success(self):
        """True if the vehicle perched."""
        return self.outcome == "success"

    def __getattr__(self, name):
        figures = self.__dict__.get("figures", {})
        if name in figures:
            return figures[name]
        raise AttributeError(name)

    def __dir__(self):
        return list(super().__dir__()) + list(self.figures)

    def __repr__(self):
        f = self.figures
        s = self.scenario
        parts = [f"{self.outcome}", f"v_n {s['normal_velocity_m_s']:g} m/s",
                 f"v_t {s['tangential_velocity_m_s']:g} m/s",
                 f"surface {s['surface_angle_deg']:g} deg"]
        if not math.isnan(f["latch_time_s"]):
            parts.append(f"latch {1e3 * f['latch_time_s']:.2f} ms")
        if not math.isnan(f["peak_rebound_force_n"]):
            parts.append(f"peak rebound {f['peak_rebound_force_n']:.3f} N")
        if not math.isnan(f["limit_margin"]):
            parts.append(f"margin {f['limit_margin']:.3f}")
        if self.trace is not None:
            parts.append(f"trace {len(self.trace)} samples")
        return "<perch.SimulationResult: " + ", ".join(parts) + ">"


def simulate(surface="vertical", vn=1.4, vt=0.0, pitch=0.0, pitch_rate=0.0, gripper=None,
             model=None, set=None, effects=None, trace=False):
    """Simulates one perching trajectory, as ``perch simulate`` does.

    Args:
        surface: ``"vertical"`` (wall), ``"inverted"`` (ceiling), ``"floor"`` or the
            inclination in degrees (0 floor, 90 wall, 180 ceiling).
        vn: touchdown speed towards the surface, m/s (> 0).
        vt: touchdown speed along the surface, m/s (positive up-slope).
        pitch: body misalignment to the surface, deg.
        pitch_rate: pitch rate at touchdown, deg/s.
        gripper: gripper preset, ``"dry-adhesive"`` or ``"microspine"`` (default: the
            model's, dry-adhesive).
        model: a model YAML overlay (only the keys you change; ``perch.params()`` lists
            them): its path, or the same as a dict (``{"foam": {"normal_damping": 4.2}}``),
            checked exactly as the file would be (messages call it ``model``).
        set: parameter overrides, a dict ``{"foam.normal_damping": 4.2}`` or a list of
            ``"key.path=value"`` strings, applied last (as ``--set``).
        effects: names of library effects to switch on (``["pad_slip"]``; ``perch effects``
            lists them).
        trace: also return the 1 kHz trace (:class:`Trace`, NumPy arrays without copies).

    Returns:
        :class:`SimulationResult`.

    Raises:
        perch.InputError: bad input, with the command line's message (file:line for model
            YAML, the key and its range for ``set``).
    """
    document, values = _perch.simulate(str(surface), float(vn), float(vt), float(pitch),
                                       float(pitch_rate), trace=bool(trace),
                                       **model_arguments(model, gripper, set, effects))
    return SimulationResult(json.loads(document), Trace(values) if trace else None)
