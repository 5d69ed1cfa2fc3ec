"""Updaters of a Gaussian search distribution from costed samples: PI-BB, CEM, CMA-ES, PoWER.

One update takes the distribution ``N(μ, Σ)`` the samples came from, the samples ``θ_k``
(B, P) and their total costs ``J_k`` (B,), and returns the next distribution and the updater's
state (a dict of float64 tensors that a learning session stores with every update, so that a
resumed run continues exactly). All of them only rank or rescale costs, so a cost's units and
offset do not matter. One module per family, with its maths:

- :mod:`~optimisation.updaters.base`: the state, the result, the :class:`Updater` protocol and
  the base of the sampling updaters;
- :mod:`~optimisation.updaters.covariance`: :class:`CovarianceRule`, how PI-BB, CEM and PoWER
  move the covariance (fixed, decay or adaptation, within ``[min_sigma, max_sigma]``);
- :mod:`~optimisation.updaters.pibb`: PI-BB (Stulp and Sigaud 2012), reward-weighted averaging;
- :mod:`~optimisation.updaters.cem`: the cross-entropy method, the Gaussian of the elites;
- :mod:`~optimisation.updaters.cmaes`: CMA-ES (Hansen 2016);
- :mod:`~optimisation.updaters.power`: PoWER (Kober and Peters 2009), importance sampling over
  the best samples so far.

This package re-exports their public names.
"""

from optimisation.updaters.base import (
    BlackBoxUpdater,
    State,
    Updater,
    UpdateResult,
    check_batch,
)
from optimisation.updaters.cem import CEM
from optimisation.updaters.cmaes import CMAES, CMAConstants
from optimisation.updaters.covariance import COVARIANCE_MODES, CovarianceRule, weighted_covariance
from optimisation.updaters.pibb import PIBB, pibb_weights
from optimisation.updaters.power import PoWER

__all__ = [
    "CEM",
    "CMAES",
    "COVARIANCE_MODES",
    "PIBB",
    "BlackBoxUpdater",
    "CMAConstants",
    "CovarianceRule",
    "PoWER",
    "State",
    "UpdateResult",
    "Updater",
    "check_batch",
    "pibb_weights",
    "weighted_covariance",
]
