"""Values made ready for JSON: numpy scalars and arrays turned into plain Python."""
from __future__ import annotations

import numpy as np


def to_jsonable(x):
    """`x` with numpy scalars and arrays turned into plain Python, recursively (dict keys become strings).

    Parameters
    ----------
    x : object
        A value, possibly a dict, list or tuple nesting numpy arrays and scalars.

    Returns
    -------
    object
        The same structure with dicts, lists (tuples become lists) and Python scalars only, ready for `json.dumps`.
    """
    if isinstance(x, dict):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x
