"""The run of a case, kept importable under its old name: the code is in poresph.run
(``from poresph.runner import run_case`` goes on working)."""

from .run import *  # noqa: F401,F403
from .run import __all__  # noqa: F401
