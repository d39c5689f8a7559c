"""Statistical tolerancing: the reject rate of a table and the largest table that meets a
reject-rate target (docs/statistical.md)."""

from .distributions import DISTRIBUTIONS, ErrorDistribution
from .rate import RejectRate, clopper_pearson, equivalent_cpk, reject_rate
from .series import chi2_mixture_stoploss, chi2_mixture_tail
from .synthesis import StatisticalTable, statistical_tolerances

__all__ = [
    "DISTRIBUTIONS",
    "ErrorDistribution",
    "RejectRate",
    "StatisticalTable",
    "chi2_mixture_stoploss",
    "chi2_mixture_tail",
    "clopper_pearson",
    "equivalent_cpk",
    "reject_rate",
    "statistical_tolerances",
]
