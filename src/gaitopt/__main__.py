"""``python -m gaitopt``: the command line, as the ``gaitopt`` script."""
import sys

from .cli import main

sys.exit(main())
