"""The thesis experiments E1-E4 run through the suite's nodes, and the report they make.

Each experiment is a module with ``TITLE``, a frozen ``Params`` dataclass (the thesis's values by
default), ``SHORT`` (the short version the demo and the tests run), ``NODES`` (the nodes it needs
besides the driver), ``slowed(params, scale)`` (the same experiment at a fraction of its speed, for a
first run on a real arm) and ``run(suite, params, out) -> Result``. :mod:`experiments.runner` is the
command line (``scripts/experiment``); :mod:`experiments.report` renders results.
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: Experiment key → module.
EXPERIMENTS = {'e1': 'experiments.e1', 'e2': 'experiments.e2', 'e3': 'experiments.e3', 'e4': 'experiments.e4'}


def load(key: str) -> ModuleType:
    """The module of experiment ``key`` (``'e1'`` ... ``'e4'``).

    Raises:
        KeyError: unknown key (the message lists the known ones).
    """
    if key not in EXPERIMENTS:
        raise KeyError(f'unknown experiment {key!r}; known: {", ".join(EXPERIMENTS)}')
    return importlib.import_module(EXPERIMENTS[key])
