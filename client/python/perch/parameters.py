"""The model's parameters and the effect library: :func:`params`, :func:`effects`."""

import json

from . import _perch
from ._common import model_arguments


def params(prefix="", model=None, gripper=None, set=None, effects=None):
    """Every model parameter, from the schema's options (``perch params --json``).

    Args:
        prefix: only parameters whose dotted name starts with this (``"foam"``).
        model, gripper, set, effects: whose values to show in ``value`` (as in
            :func:`perch.simulate`: ``model`` a path or a dict); ``default`` is always the
            paper model's.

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


def effects(name=None):
    """The library of model effects (``perch effects --json``, from the schema's options in
    effects.proto): what ``effects=`` switches on and ``perch.calibrate`` tries.

    Args:
        name: only this effect.

    Returns:
        pandas.DataFrame, one row per effect parameter (an effect without parameters has
        one row with ``parameter`` None), in the library's order, with columns ``effect``,
        ``parameter`` (``effects=["NAME.PARAM=VALUE"]`` sets it), ``unit``, ``min``,
        ``max`` (the accepted range), ``typical`` (the value ``effects=["NAME"]`` uses),
        ``description`` (of the parameter), ``changes_outcomes`` (False: the effect only
        changes force traces), ``signature`` (what it does to trials) and
        ``effect_description``.

    Raises:
        perch.InputError: no effect is called ``name``.
    """
    import pandas as pd

    library = json.loads(_perch.effects_json())["effects"]
    if name is not None:
        library = [e for e in library if e["name"] == name]
        if not library:
            from .errors import InputError
            names = ", ".join(e["name"] for e in json.loads(_perch.effects_json())["effects"])
            raise InputError(f"no effect '{name}' (the library: {names})")
    rows = []
    for e in library:
        common = dict(effect=e["name"], changes_outcomes=e["changes_outcomes"],
                      signature=e["signature"], effect_description=e["doc"])
        for p in e["parameters"] or [None]:
            row = dict(effect=e["name"])
            if p is None:
                row.update(parameter=None, unit="", min=float("nan"), max=float("nan"),
                           typical=float("nan"), description="")
            else:
                row.update(parameter=p["name"], unit=p["unit"], min=float(p["range"][0]),
                           max=float(p["range"][1]), typical=float(p["typical"]),
                           description=p["doc"])
            row.update(common)
            rows.append(row)
    return pd.DataFrame(rows, columns=["effect", "parameter", "unit", "min", "max", "typical",
                                       "description", "changes_outcomes", "signature",
                                       "effect_description"])
