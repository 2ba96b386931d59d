"""Argument conversion shared by the perch modules."""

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


def model_arguments(model, gripper, sets, effects):
    """Keyword arguments of the extension's model source (cli::ModelSource)."""
    return dict(model_file=path_string(model), gripper=gripper or "", sets=set_strings(sets),
                effects=name_list(effects))
