"""gaitopt: minimum-energy periodic running gaits for biped robots.

>>> import gaitopt
>>> sol = gaitopt.solve()            # the paper's Table I robot, Table II gait
>>> sol.status, sol.costs["positive-work"], sol.verification["energy_balance_residual_W"]
>>> solver = gaitopt.Solver()        # one built NLP, many gaits (warm-started)
>>> faster = solver.solve(step_length=0.6, step_period=0.5)
"""
__version__ = "0.1.0"

from .api import Solver, solve  # noqa: E402
from .config import Config, load as load_config, from_dict, preset  # noqa: E402
from .errors import ConfigError, GaitoptError  # noqa: E402
from .results.io import write_outputs  # noqa: E402
from .results.solution import Solution  # noqa: E402

__all__ = ["solve", "Solver", "Config", "load_config", "from_dict", "preset", "ConfigError", "GaitoptError",
           "Solution", "write_outputs", "__version__"]
