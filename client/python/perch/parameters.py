"""The model's parameters: :func:`params`."""

import json

from . import _perch
from ._common import model_arguments


def params(prefix="", model=None, gripper=None, set=None, effects=None):
    """Every model parameter, from the schema's options (``perch params --json``).

    Args:
        prefix: only parameters whose dotted name starts with this (``"foam"``).
        model, gripper, set, effects: whose values to show in ``value`` (as in
            :func:`perch.simulate`); ``default`` is always the paper model's.

    Returns:
        pandas.DataFrame indexed by ``name`` (the key ``set=``, model YAML and sweep
        uncertainty accept) with columns ``value``, ``default``, ``unit``, ``min``,
        ``max`` (the accepted range; NaN where unbounded), ``type`` (number, integer,
        boolean, choice, name, list), ``choices`` (for choices and presets, else None),
        ``changed`` (value differs from the paper's) and ``description``.

    Raises:
        perch.InputError: no parameter starts with ``prefix``, or a bad model/set.
    """
    import numpy as np
    import pandas as pd

    rows = json.loads(_perch.params_json(prefix=prefix,
                                         **model_arguments(model, gripper, set, effects)))
    if not rows:
        from .errors import InputError
        raise InputError(f"no parameter starts with '{prefix}' (perch.params() lists them all)")
    df = pd.DataFrame({
        "name": [p["name"] for p in rows],
        "value": [p["value"] for p in rows],
        "default": [p["default"] for p in rows],
        "unit": [p["unit"] or "" for p in rows],
        "min": np.array([np.nan if p["min"] is None else p["min"] for p in rows], dtype=float),
        "max": np.array([np.nan if p["max"] is None else p["max"] for p in rows], dtype=float),
        "type": [p["type"] for p in rows],
        "choices": [p.get("choices") for p in rows],
        "changed": [p["value"] != p["default"] for p in rows],
        "description": [p["doc"] for p in rows],
    })
    return df.set_index("name")
