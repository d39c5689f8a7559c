"""Statistical tolerancing: the reject rate of a table and the largest table that meets a
reject-rate target (docs/statistical.md).  The names load on first use: the distributions
need numpy only, the rates scipy.special (a study without a statistical section loads
neither)."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .distributions import DISTRIBUTIONS, ErrorDistribution
    from .rate import RejectRate, clopper_pearson, equivalent_cpk, reject_rate
    from .robots import RobotRate, robot_rate
    from .series import chi2_mixture_stoploss, chi2_mixture_tail
    from .synthesis import StatisticalTable, statistical_tolerances

_LAZY = {
    "DISTRIBUTIONS": ".distributions",
    "ErrorDistribution": ".distributions",
    "RejectRate": ".rate",
    "RobotRate": ".robots",
    "StatisticalTable": ".synthesis",
    "chi2_mixture_stoploss": ".series",
    "chi2_mixture_tail": ".series",
    "clopper_pearson": ".rate",
    "equivalent_cpk": ".rate",
    "reject_rate": ".rate",
    "robot_rate": ".robots",
    "statistical_tolerances": ".synthesis",
}

__all__ = [
    "DISTRIBUTIONS",
    "ErrorDistribution",
    "RejectRate",
    "RobotRate",
    "StatisticalTable",
    "chi2_mixture_stoploss",
    "chi2_mixture_tail",
    "clopper_pearson",
    "equivalent_cpk",
    "reject_rate",
    "robot_rate",
    "statistical_tolerances",
]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])
