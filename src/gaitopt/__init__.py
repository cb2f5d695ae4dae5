"""gaitopt: minimum-energy periodic running gaits for biped robots.

>>> import gaitopt
>>> sol = gaitopt.solve()            # the paper's Table I robot, Table II gait
>>> sol.status, sol.costs["positive-work"], sol.verification["energy_balance_residual_W"]
>>> solver = gaitopt.Solver()        # one built NLP, many gaits (warm-started)
>>> faster = solver.solve(step_length=0.6, step_period=0.5)
"""
import importlib
from typing import TYPE_CHECKING

from ._version import __version__
from .errors import ConfigError, GaitoptError
from .stop import Interrupted, Terminated

if TYPE_CHECKING:
    from .api import Solver, solve
    from .config import Config, load as load_config, from_dict, preset
    from .results.io import write_outputs
    from .results.solution import Solution

# imported on first use: `import gaitopt` (which the `gaitopt` command does before its own code
# runs) stays light, so that a Ctrl-C in the first second reaches the command's handler
_LAZY = {"solve": (".api", "solve"), "Solver": (".api", "Solver"), "Config": (".config", "Config"),
         "load_config": (".config", "load"), "from_dict": (".config", "from_dict"), "preset": (".config", "preset"),
         "write_outputs": (".results.io", "write_outputs"), "Solution": (".results.solution", "Solution")}


def __getattr__(name: str):
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module, __name__), attr)
    elif not name.startswith("__"):
        try:                                        # a submodule not imported yet (gaitopt.api)
            value = importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value

__all__ = ["solve", "Solver", "Config", "load_config", "from_dict", "preset", "ConfigError", "GaitoptError",
           "Solution", "write_outputs", "Interrupted", "Terminated", "__version__"]
