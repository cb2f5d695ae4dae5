"""gaitopt: minimum-energy periodic running gaits for biped robots.

>>> import gaitopt
>>> sol = gaitopt.solve()            # the paper's Table I robot, Table II gait
>>> sol.status, sol.costs["positive-work"], sol.verification["energy_balance_residual_W"]
>>> solver = gaitopt.Solver()        # one built NLP, many gaits (warm-started)
>>> faster = solver.solve(step_length=0.6, step_period=0.5)
"""
from ._version import __version__
from .api import Solver, solve
from .config import Config, load as load_config, from_dict, preset
from .errors import ConfigError, GaitoptError
from .results.io import write_outputs
from .results.solution import Solution
from .stop import Interrupted, Terminated

__all__ = ["solve", "Solver", "Config", "load_config", "from_dict", "preset", "ConfigError", "GaitoptError",
           "Solution", "write_outputs", "Interrupted", "Terminated", "__version__"]
