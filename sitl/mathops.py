"""Array-generic elementwise operations.

The model is written once against a small namespace of operations so that the same
equations run on Python floats (one vehicle, fast) and on numpy arrays (a batch of
vehicles, vectorised). ``SCALAR`` and ``ARRAY`` are the two namespaces.

Part of sitl's client API (``sitl.CLIENT_API``): the controller's maths is written
against the same namespaces.
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np


def _where_scalar(cond, a, b):
    return a if cond else b


SCALAR = SimpleNamespace(
    sqrt=math.sqrt,
    exp=math.exp,
    where=_where_scalar,
    maximum=max,
    minimum=min,
    abs=abs,
)

ARRAY = SimpleNamespace(
    sqrt=np.sqrt,
    exp=np.exp,
    where=np.where,
    maximum=np.maximum,
    minimum=np.minimum,
    abs=np.abs,
)
