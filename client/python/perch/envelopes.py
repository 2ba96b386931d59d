"""Sweeps and landing envelopes: :func:`run`, :class:`Envelope`, :func:`read_envelope`."""

import io
import json
import math
import os
import sys

from . import _perch
from ._common import path_string, set_strings

# The colours of the command line's figures (client/plot/envelope_plot.h), so a Python
# figure reads like envelope.png.
OUTCOME_COLOURS = {
    "success": (0.12, 0.38, 0.78),
    "no_latch": (0.33, 0.33, 0.33),
    "jam": (0.78, 0.45, 0.10),
    "pad_failure": (0.94, 0.36, 0.36),
    "slip": (0.52, 0.26, 0.68),
    "solver_error": (0.0, 0.0, 0.0),
}


def _shade(rgb, p_hat):
    """Blend towards white by the distance of p_hat from 0.5 (as envelope.png)."""
    s = 0.25 + 0.75 * abs(2 * p_hat - 1)
    return tuple(1 - s * (1 - c) for c in rgb)


class Progress:
    """A progress report of :func:`run`: ``done`` and ``total`` trajectories, ``rate``
    (trajectories/s), ``eta_s``, ``by_outcome`` counts so far, ``elapsed_s``, ``time``
    (Unix seconds when it was taken) and ``text`` (the line ``perch run`` prints)."""

    def __init__(self, d):
        self.done = d["done"]
        self.total = d["total"]
        self.elapsed_s = d["elapsed_s"]
        self.by_outcome = d["by_outcome"]
        self.text = d["text"]
        self.time = d["time"]

    @property
    def fraction(self):
        """done / total (1.0 for an empty sweep)."""
        return self.done / self.total if self.total else 1.0

    @property
    def rate(self):
        """Trajectories per second so far."""
        return self.done / self.elapsed_s if self.elapsed_s > 0 else math.nan

    @property
    def eta_s(self):
        """Seconds left at the rate so far (NaN before the first trajectory)."""
        r = self.rate
        return (self.total - self.done) / r if r and r > 0 else math.nan

    def __repr__(self):
        return f"<perch.Progress: {self.text}>"


class _ProgressPrinter:
    """progress=True: the command line's progress line on sys.stderr, redrawn."""

    def __init__(self):
        self.tty = hasattr(sys.stderr, "isatty") and sys.stderr.isatty()
        self.last = -1.0
        self.width = 0

    def __call__(self, p):
        if not self.tty and p.done < p.total and p.elapsed_s - self.last < 5.0:
            return
        self.last = p.elapsed_s
        line = p.text
        if self.tty:
            sys.stderr.write("\r" + line.ljust(self.width))
        else:
            sys.stderr.write(line + "\n")
        self.width = len(line)
        sys.stderr.flush()

    def finish(self):
        if self.tty and self.width:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _sweep_source(sweep):
    """(text_or_path, is_text, source name) for a path, YAML text or a dict."""
    if isinstance(sweep, dict):
        # JSON is YAML: the dict's keys are the sweep file's (client/examples/README.md).
        return json.dumps(sweep, indent=1), True, "<dict>"
    if isinstance(sweep, os.PathLike):
        return os.fspath(sweep), False, os.fspath(sweep)
    if isinstance(sweep, str):
        if "\n" in sweep or ":" in sweep and not os.path.exists(sweep):
            return sweep, True, "<string>"
        return sweep, False, sweep
    raise TypeError(f"sweep must be a path, YAML text or a dict, not {type(sweep).__name__}")


def load_sweep(sweep, set=None):
    """Reads and checks a sweep as ``perch run`` does, without running it.

    Args:
        sweep: a sweep YAML file's path, YAML text, or a dict of the same keys.
        set: overrides for every configuration's model (dict or ``"key=value"`` list), as
            ``perch run --set``.

    Returns:
        the resolved sweep (``name``, ``cells``, ``samples_per_cell``, ``seed``).

    Raises:
        perch.InputError: with the command line's message: file:line:column and the key
            for YAML (``<string>:LINE`` for text, ``<dict>`` for a dict).
    """
    text, is_text, source = _sweep_source(sweep)
    return _perch.load_sweep(text, is_text, source, os.getcwd(), set_strings(set))


def run(sweep, threads=None, progress=True, set=None, cells_per_job=1, samples_per_job=0,
        progress_interval=0.2):
    """Runs a sweep in this process, as ``perch run`` does, and returns its :class:`Envelope`.

    The simulation runs on ``threads`` C++ threads with the GIL released: other Python
    threads (another ``run`` too) go on meanwhile. Ctrl-C stops it cleanly: every thread
    finishes its trajectory, then KeyboardInterrupt is raised with the partial envelope
    (``complete`` False) in its ``envelope`` attribute (``except KeyboardInterrupt as e:
    e.envelope.save(...)``). Uncaught, it ends Python as any Ctrl-C does (exit status 130
    in a shell, like ``perch run``).

    Args:
        sweep: a sweep YAML path, YAML text or a dict (``client/examples/README.md``).
        threads: worker threads (default: all cores).
        progress: True prints the command line's progress line on stderr; False nothing;
            a callable receives a :class:`Progress` about every ``progress_interval`` s
            (on the calling thread; an exception it raises stops the run and is re-raised,
            with the partial envelope in its ``envelope`` attribute).
        set: overrides for every configuration's model, as ``perch run --set``.
        cells_per_job, samples_per_job: scheduling only (the envelope is the same).

    Returns:
        :class:`Envelope`, equal value for value to what ``perch run`` writes.

    Raises:
        perch.InputError: a bad sweep (file:line), refused before any work starts.
        KeyboardInterrupt: Ctrl-C, with the partial envelope in ``.envelope``.
    """
    loaded = sweep if isinstance(sweep, _perch.Sweep) else load_sweep(sweep, set)
    if threads is None:
        threads = os.cpu_count() or 1
    printer = None
    callback = None
    if progress is True:
        printer = _ProgressPrinter()
        callback = lambda d: printer(Progress(d))  # noqa: E731
    elif callable(progress):
        callback = lambda d: progress(Progress(d))  # noqa: E731
    try:
        data, error = _perch.run(loaded, int(threads), int(cells_per_job), int(samples_per_job),
                                 callback, float(progress_interval))
    finally:
        if printer:
            printer.finish()
    env = Envelope(data)
    if error is not None:
        # The exception itself (a plain KeyboardInterrupt for Ctrl-C, so Python still ends
        # with SIGINT when nothing catches it), carrying what was done.
        if isinstance(error, KeyboardInterrupt) and not error.args:
            error.args = (f"{env.name}: interrupted after {data.trajectories:,} of "
                          f"{loaded.cells * loaded.samples_per_cell:,} trajectories; the "
                          "partial envelope is in .envelope",)
        try:
            error.envelope = env
        except AttributeError:
            pass
        raise error
    return env


def read_envelope(dir):
    """Reads the envelope ``perch run --out DIR`` (or :meth:`Envelope.save`) wrote.

    Raises:
        perch.InputError: no envelope.json in ``dir`` (or not one Perch can read).
    """
    return Envelope(_perch.read_envelope(path_string(dir)))


class Envelope:
    """A landing envelope: per cell (configuration, surface angle, pitch, v_n, v_t) the
    trajectories per outcome, the success probability with 95% Wilson and Jeffreys
    intervals, the dominant failure and mean figures (``client/envelope/ENVELOPE_FORMAT.md``).

    Attributes:
        cells: pandas.DataFrame with exactly the columns and values of envelope.csv.
        panels: pandas.DataFrame, one row per panel (configuration x surface x pitch): the
            grid, success area in (m/s)^2, perching v_n range at v_t closest to 0 (m/s),
            uncertain cells, cells per dominant failure.
        provenance: dict (sweep, perch version and commit, SUNDIALS build, solver, model
            hash, seed, samples per cell, complete).
        name, complete: the sweep's name; whether every cell has its planned samples.
        seconds, trajectories, started_at, finished_at: of a run in this process (Unix
            seconds; NaN for an envelope read from files).
    """

    def __init__(self, data):
        self._data = data
        self._cells = None

    name = property(lambda self: self._data.name, doc="The sweep's name.")
    complete = property(lambda self: self._data.complete,
                        doc="True when every cell has its planned samples.")
    seconds = property(lambda self: self._data.seconds,
                       doc="Wall seconds of the run in this process (NaN if read from files).")
    trajectories = property(lambda self: self._data.trajectories,
                            doc="Trajectories simulated by the run in this process (0 if read).")
    started_at = property(lambda self: self._data.started_at,
                          doc="Unix seconds when the run started (NaN if read from files).")
    finished_at = property(lambda self: self._data.finished_at,
                           doc="Unix seconds when the run ended (NaN if read from files).")

    @property
    def cells(self):
        """envelope.csv as a pandas DataFrame: the same columns and values (units in the
        column names: ``normal_velocity_m_s``, ``p_hat`` 1, ``mean_latch_time_s``)."""
        if self._cells is None:
            import pandas as pd

            # Parsed from the same text the CLI writes, so the two are equal value for value.
            self._cells = pd.read_csv(io.StringIO(self._data.csv_text()))
        return self._cells

    def csv_text(self):
        """envelope.csv's content, byte for byte."""
        return self._data.csv_text()

    @property
    def panels(self):
        """One row per panel (configuration x surface angle deg x pitch deg): grid, success
        area (m/s)^2, perching v_n range (m/s) at v_t closest to 0, uncertain cells, cells
        per dominant failure."""
        import pandas as pd

        return pd.DataFrame(self._data.panels())

    @property
    def provenance(self):
        """dict: sweep name, perch version and commit, SUNDIALS build, solver, model hash,
        seed, samples per cell, complete."""
        return self._data.provenance()

    def summary(self):
        """The text ``perch envelope DIR`` prints."""
        return self._data.summary_text()

    def save(self, dir, force=False, measured=None):
        """Writes envelope.csv, envelope.csv-metadata.json, envelope.json, envelope.svg and
        envelope.png into ``dir``, the same files ``perch run --out dir`` writes.

        ``dir`` must be new, empty or an earlier output of the same sweep unless ``force``.
        ``measured``: a trials CSV to overlay as k/n markers (``perch run --measured``).
        """
        self._data.save(path_string(dir), bool(force), path_string(measured))

    def compare(self, other):
        """Compares ``other`` (a new design) with this envelope (the base), as ``perch
        compare BASE NEW``: cells gained and lost per panel.

        Raises:
            perch.InputError: the panels or grids do not match.
        """
        rows, text = self._data.compare(other._data)
        return Comparison(rows, text, self, other)

    def plot(self, ax=None, panel=None, measured=None):
        """Draws the envelope like the paper's Fig. 9 with matplotlib: v_n (m/s) on x, v_t
        (m/s) on y, each cell coloured by its dominant outcome (success blue, no latch grey,
        jam brown, pad failure red) and shaded by its success probability, cells whose 95%
        interval contains 0.5 outlined.

        Args:
            ax: an Axes to draw one panel into; None makes a figure with a row of panels.
            panel: the panel to draw into ``ax`` (index or configuration name; default 0).
            measured: a trials DataFrame or CSV path: k/n markers at the measured points.

        Returns:
            the matplotlib Figure.
        """
        import matplotlib.pyplot as plt

        panels = self._data.panels()
        if ax is None:
            count = len(panels)
            fig, axes = plt.subplots(1, count, figsize=(4.8 * count, 4.2), squeeze=False)
            for i, a in enumerate(axes[0]):
                self._draw_panel(a, i, panels, measured)
            from matplotlib.patches import Patch

            handles = [Patch(color=c, label=o.replace("_", " "))
                       for o, c in OUTCOME_COLOURS.items()
                       if o in set(self.cells["dominant_failure"].dropna()) or o == "success"]
            fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False)
            fig.suptitle(self.name)
            fig.tight_layout(rect=(0, 0.07, 1, 1))
            return fig
        if panel is None:
            index = 0
        elif isinstance(panel, str):
            index = [p["configuration"] for p in panels].index(panel)
        else:
            index = int(panel)
        self._draw_panel(ax, index, panels, measured)
        return ax.figure

    def _draw_panel(self, ax, index, panels, measured):
        import numpy as np
        from matplotlib.patches import Rectangle

        p = panels[index]
        vns = np.asarray(p["normal_velocities_m_s"])
        vts = np.asarray(p["tangential_velocities_m_s"])
        dvn = np.diff(vns).min() if len(vns) > 1 else 0.1
        dvt = np.diff(vts).min() if len(vts) > 1 else 0.1
        cells = self.cells
        layout = self._data.cell_layout()
        mine = np.flatnonzero(layout["panel"] == index)
        for i in mine:
            row = cells.iloc[i]
            vn, vt = vns[layout["vn_index"][i]], vts[layout["vt_index"][i]]
            if row["n"] == 0:
                colour, hatch = (0.95, 0.95, 0.95), "//"
            else:
                p_hat = row["p_hat"]
                failure = row["dominant_failure"]
                outcome = "success" if p_hat >= 0.5 or not isinstance(failure, str) else failure
                colour, hatch = _shade(OUTCOME_COLOURS[outcome], p_hat), None
            ax.add_patch(Rectangle((vn - dvn / 2, vt - dvt / 2), dvn, dvt, facecolor=colour,
                                   edgecolor="white", linewidth=0.4, hatch=hatch))
            if row["uncertain_boundary"] == 1:
                ax.add_patch(Rectangle((vn - dvn * 0.4, vt - dvt * 0.4), dvn * 0.8, dvt * 0.8,
                                       fill=False, edgecolor="black", linewidth=0.6))
        if measured is not None:
            self._draw_measured(ax, p["configuration"], measured)
        ax.set_xlim(vns[0] - dvn / 2, vns[-1] + dvn / 2)
        ax.set_ylim(vts[0] - dvt / 2, vts[-1] + dvt / 2)
        ax.set_xlabel("normal velocity v_n (m/s)")
        ax.set_ylabel("tangential velocity v_t (m/s)")
        ax.set_title(p["panel"])

    @staticmethod
    def _draw_measured(ax, configuration, measured):
        import pandas as pd

        trials = measured if isinstance(measured, pd.DataFrame) else pd.read_csv(measured)
        mine = trials[trials["configuration"] == configuration]
        groups = mine.groupby(["normal_velocity_m_s", "tangential_velocity_m_s"])
        for (vn, vt), g in groups:
            k = int((g["outcome"] == "success").sum())
            ax.plot(vn, vt, "o", markerfacecolor="white", markeredgecolor="black", markersize=5)
            ax.annotate(f"{k}/{len(g)}", (vn, vt), textcoords="offset points", xytext=(4, 4),
                        fontsize=7)

    def __repr__(self):
        state = "complete" if self.complete else "INCOMPLETE"
        panels = self._data.panels()
        parts = []
        for p in panels:
            text = f"{p['panel']}: {p['success_cells']}/{p['cells']} cells perch"
            if not math.isnan(p["success_area_m2_s2"]):
                text += f", area {p['success_area_m2_s2']:.2f} (m/s)^2"
            if not math.isnan(p["min_perch_vn_m_s"]):
                text += (f", v_n {p['min_perch_vn_m_s']:g}-{p['max_perch_vn_m_s']:g} m/s "
                         f"at v_t {p['row_vt_m_s']:g}")
            parts.append(text)
        n = self._data.planned_per_cell
        return (f"<perch.Envelope {self.name!r} ({state}, {len(self.cells)} cells x {n} samples): "
                + "; ".join(parts) + ">")


class Comparison:
    """``perch compare``'s result: per panel the cells gained and lost (p_hat crossing 0.5),
    the success areas in (m/s)^2 and the perching v_n range (m/s) of base and new.

    Attributes:
        panels: pandas.DataFrame, one row per panel.
        gained, lost: pandas.DataFrame of the cells (panel, v_n, v_t, base and new p_hat).
        text: the text ``perch compare`` prints.
    """

    def __init__(self, rows, text, base, new):
        import pandas as pd

        self.text = text
        self.base, self.new = base, new
        self.panels = pd.DataFrame([{k: v for k, v in r.items() if k not in ("gained", "lost")}
                                    for r in rows])
        changes = {"gained": [], "lost": []}
        for r in rows:
            for kind in changes:
                for c in r[kind]:
                    changes[kind].append(dict(panel=r["panel"], **c))
        columns = ["panel", "normal_velocity_m_s", "tangential_velocity_m_s", "base_p_hat",
                   "new_p_hat"]
        self.gained = pd.DataFrame(changes["gained"], columns=columns)
        self.lost = pd.DataFrame(changes["lost"], columns=columns)

    def plot(self, ax=None, panel=None):
        """The new envelope with the base's success boundary (p_hat >= 0.5) drawn dashed,
        like Fig. 11. Returns the Figure."""
        import numpy as np

        fig = self.new.plot(ax=ax, panel=panel)
        axes = [ax] if ax is not None else fig.axes
        base_panels = self.base._data.panels()
        index = 0 if panel is None or ax is None else (
            [p["configuration"] for p in base_panels].index(panel) if isinstance(panel, str)
            else int(panel))
        for i, a in enumerate(axes):
            bi = index if ax is not None else i
            p = base_panels[bi]
            vns = np.asarray(p["normal_velocities_m_s"])
            vts = np.asarray(p["tangential_velocities_m_s"])
            grid = np.full((len(vts), len(vns)), np.nan)
            layout = self.base._data.cell_layout()
            cells = self.base.cells
            for c in np.flatnonzero(layout["panel"] == bi):
                grid[layout["vt_index"][c], layout["vn_index"][c]] = cells["p_hat"].iloc[c]
            a.contour(vns, vts, grid, levels=[0.5], colors="black", linestyles="dashed",
                      linewidths=1.2)
        return fig

    def __repr__(self):
        parts = [f"{r.panel}: +{r.cells_gained} -{r.cells_lost} cells, area "
                 f"{r.base_success_area:.2f} -> {r.new_success_area:.2f} (m/s)^2"
                 for r in self.panels.itertuples()]
        return f"<perch.Comparison {self.new.name!r} vs {self.base.name!r}: " + "; ".join(parts) + ">"
