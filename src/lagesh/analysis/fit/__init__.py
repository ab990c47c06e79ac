"""Estimating a model's parameters from measured data (``lagesh fit``).

* :mod:`~lagesh.analysis.fit.data` — :class:`Record` (a test run's time history),
  :class:`ModalPoint` (a measured mode), read from CSV files and checked;
* :mod:`~lagesh.analysis.fit.estimate` — :class:`FitRequest`, :func:`fit` /
  :func:`iter_fit`, :class:`FitResult` with :class:`Estimate` per parameter.

Pure: numpy and scipy, no Qt or pyplot.
"""

from lagesh.analysis.fit.data import ModalPoint, Record, read_modal, read_record
from lagesh.analysis.fit.estimate import Estimate, FitRequest, FitResult, fit, iter_fit

__all__ = ["Estimate", "FitRequest", "FitResult", "ModalPoint", "Record", "fit", "iter_fit",
           "read_modal", "read_record"]
