"""Argument conversion shared by the perch modules."""

import json
import os


def set_strings(values):
    """``--set`` strings from a dict ``{"foam.normal_damping": 4.2}`` or a list of
    ``"key=value"`` strings."""
    if values is None:
        return []
    if isinstance(values, str):
        return [values]
    if isinstance(values, dict):
        out = []
        for key, value in values.items():
            if isinstance(value, bool):
                value = "true" if value else "false"
            elif isinstance(value, float):
                value = repr(value)
            out.append(f"{key}={value}")
        return out
    return [str(v) for v in values]


def path_string(path):
    """'' for None, else the path as a string (str or os.PathLike)."""
    return "" if path is None else os.fspath(path)


def name_list(values):
    if values is None:
        return []
    if isinstance(values, str):
        return [values]
    return [str(v) for v in values]


def _plain(value):
    """NumPy scalars and arrays in a model dict, as JSON values."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"model: {type(value).__name__} {value!r} is not a number, string, list "
                    "or dict")


def model_text(model):
    """A model= dict as the YAML (JSON) text the loader reads; messages call it ``model``
    and its lines are those of ``json.dumps(model, indent=2)``."""
    return json.dumps(model, indent=2, default=_plain)


def model_arguments(model, gripper, sets, effects):
    """Keyword arguments of the extension's model source (cli::ModelSource): ``model`` a
    path (str or os.PathLike) or a dict (the model YAML's keys, nested or dotted)."""
    if isinstance(model, dict):
        file, text = "", model_text(model)
    else:
        file, text = path_string(model), ""
    return dict(model_file=file, model_text=text, gripper=gripper or "",
                sets=set_strings(sets), effects=name_list(effects))
