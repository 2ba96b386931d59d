"""Calibration from Python: :func:`synth` (launcher-like trials with hidden effects) and
:func:`calibrate` (where do model and trials disagree, which effect explains it)."""

import json
import math
import os
import tempfile

from . import _perch
from ._common import name_list, path_string


def read_trials(path):
    """Reads a trials CSV (``client/trials/TRIALS_FORMAT.md``) into a DataFrame; its
    ``attrs["path"]`` remembers the file (trace paths in it are relative to it)."""
    import pandas as pd

    df = pd.read_csv(path, comment="#")
    df.attrs["path"] = os.path.abspath(path_string(path))
    return df


def synth(design, effects=None, seed=1, out=None, traces=None, wear=0.0, perturb=0,
          perturb_scale=1.0, scatter_scale=1.0, modeless=False, missing=0.0, trials=0):
    """Measured-like launcher trials from the model with hidden effects, as ``perch synth``.

    Args:
        design: calibration design YAML (``client/examples/calibration-design.yaml``).
        effects: hidden effects, ``"NAME"``, ``"NAME=VALUE"`` or ``"NAME.PARAM=VALUE"``
            (``"pad_slip.max_travel=0.004"``: 4 mm, SI units as ``perch effects`` lists).
        seed: seed of the trials' draws (the result is a pure function of the arguments).
        out: trials CSV to write (default: a temporary file).
        traces: also write a force trace per trial into this directory.
        wear, perturb, perturb_scale, scatter_scale, modeless, missing, trials: as ``perch
            synth``'s options (CALIBRATION.md): a lab whose base model is not the analyst's.

    Returns:
        pandas.DataFrame of the trials (as :func:`read_trials` reads the CSV), with
        ``attrs["summary"]``: trials, traces, dropped, counts per outcome class and the
        perturbation factors applied.

    Raises:
        perch.InputError: a bad design (file:line) or effect setting.
        KeyboardInterrupt: Ctrl-C: the simulations stop at their next trajectory and the
            partial trials file is removed (as ``perch run`` stops on Ctrl-C).
    """
    if out is None:
        handle, out = tempfile.mkstemp(prefix="perch-synth-", suffix=".csv")
        os.close(handle)
    summary = _perch.synth(path_string(design), name_list(effects), int(seed), float(wear),
                           path_string(out), path_string(traces), int(perturb),
                           float(perturb_scale), float(scatter_scale), bool(modeless),
                           float(missing), int(trials))
    df = read_trials(out)
    df.attrs["summary"] = summary
    return df


class CalibrationResult:
    """What ``perch calibrate`` concludes (``calibration.json``; CALIBRATION.md).

    Attributes:
        verdict: ``named``, ``ambiguous``, ``unexplained``, ``no_discrepancy`` or
            ``failure``.
        reason: the sentence explaining the verdict.
        effect: the first effect named (str), the rivals (list) when ambiguous, or None.
        effects: every effect added, in order.
        model_fits: whether the model with them fits the trials.
        share_explained: share of the discrepancy the effects explain (0..1).
        parameters: pandas.DataFrame of the fitted parameters (name, value, unit,
            nuisance, interval95 lo/hi).
        gap_before, gap_after: held-out deviance of the model before and after.
        remaining_misfit: where the misfit is left (by configuration, speed, outcome).
        cells: pandas.DataFrame per measured condition (k/n, P before and after, ...).
        dir: the output directory (report.md, model.yaml, envelopes).
        json: the whole calibration.json (dict).
    """

    def __init__(self, document, out_dir):
        import pandas as pd

        self.json = document
        self.dir = out_dir
        self.verdict = document.get("verdict")
        self.reason = document.get("reason")
        self.effect = document.get("effect")
        self.effects = document.get("effects", [])
        self.model_fits = document.get("model_fits")
        self.share_explained = document.get("share_explained")
        self.gap_before = document.get("gap_before")
        self.gap_after = document.get("gap_after")
        self.remaining_misfit = document.get("remaining_misfit")
        rows = []
        for p in document.get("parameters", []):
            lo, hi = p.get("interval95", [math.nan, math.nan])
            rows.append(dict(name=p["name"], value=p["value"], unit=p.get("unit", ""),
                             nuisance=p.get("nuisance", False), interval95_lo=lo,
                             interval95_hi=hi))
        self.parameters = pd.DataFrame(
            rows, columns=["name", "value", "unit", "nuisance", "interval95_lo", "interval95_hi"])
        self.cells = pd.DataFrame(document.get("cells", []))

    @property
    def report(self):
        """report.md's text."""
        with open(os.path.join(self.dir, "report.md")) as f:
            return f.read()

    def __repr__(self):
        if self.verdict is None:  # score_only
            return (f"<perch.CalibrationResult: score only, deviance {self.json['deviance']:.2f}, "
                    f"log loss {self.json['log_loss']:.4f}>")
        effect = f" ({self.effect})" if isinstance(self.effect, str) else (
            f" ({' | '.join(self.effect)})" if isinstance(self.effect, list) else "")
        gaps = ""
        if self.gap_before is not None and self.gap_after is not None:
            gaps = f", gap {self.gap_before:.1f} -> {self.gap_after:.1f}"
        return f"<perch.CalibrationResult: {self.verdict}{effect}{gaps}>"


def calibrate(trials, model=None, out=None, scatter=(0.05, 0.05, 2.0), samples=64, seed=1,
              threads=2, candidates=None, base_shifts=None, bootstrap=200, lapse=None, envelopes=True,
              score_only=False, log=None):
    """Runs ``perch calibrate``'s workflow on launcher trials.

    Args:
        trials: a trials DataFrame (:func:`synth`, :func:`read_trials`, or your own with the
            columns of TRIALS_FORMAT.md) or a trials CSV path.
        model: model YAML overlay, a path or a dict (written to ``out/model-given.yaml``,
            which messages then name; default: the paper's model).
        out: output directory (default: a new temporary directory; see ``result.dir``).
        scatter: launcher scatter, 1 sigma: (v_n m/s, v_t m/s, pitch deg).
        samples: Monte Carlo samples per condition.
        seed: seed of the prediction's draws.
        threads: threads.
        candidates: effects to try (default: the whole library, ``perch effects``).
        base_shifts: base shifts to try beside them (``--base-shifts``: ``["default"]`` the
            whole table, ``["none"]`` none, or names such as ``"foam.damping"``).
        bootstrap: parametric-bootstrap replicates for the fit tests.
        lapse: fix the lapse rate instead of fitting it.
        envelopes: also compute the before/after envelopes and the discrepancy map.
        score_only: only score the model as given (deviance, log loss; no fitting).
        log: a callable receiving each progress line (default: none).

    Returns:
        :class:`CalibrationResult`.

    Raises:
        perch.InputError: bad trials (file:line and the column), model or options.
        KeyboardInterrupt: Ctrl-C: the fit stops at its next trajectory, no result is
            written (files of stages already done may remain in ``out``).
    """
    import pandas as pd

    if out is None:
        out = tempfile.mkdtemp(prefix="perch-calibrate-")
    out = path_string(out)
    if isinstance(model, dict):
        from ._common import model_text

        os.makedirs(out, exist_ok=True)
        given = os.path.join(out, "model-given.yaml")
        with open(given, "w") as f:
            f.write(model_text(model) + "\n")
        model = given
    temporary = None
    if isinstance(trials, pd.DataFrame):
        if "path" in trials.attrs:
            # Trace paths in a trials file are relative to it: write beside the original.
            handle, temporary = tempfile.mkstemp(prefix=".perch-trials-", suffix=".csv",
                                                 dir=os.path.dirname(trials.attrs["path"]))
            os.close(handle)
            path = temporary
        else:
            os.makedirs(out, exist_ok=True)
            path = os.path.join(out, "trials.csv")  # kept: the report refers to it
        trials.to_csv(path, index=False)
    else:
        path = path_string(trials)
    try:
        document = _perch.calibrate(path, path_string(model), out, [float(s) for s in scatter],
                                    int(samples), int(seed), int(threads), name_list(candidates),
                                    name_list(base_shifts), bool(score_only), int(bootstrap),
                                    -1.0 if lapse is None else float(lapse), bool(envelopes), log)
    finally:
        if temporary:
            os.unlink(temporary)
    return CalibrationResult(json.loads(document), out)
