"""The former name of :mod:`isobridge.registry` (the named controllers), kept so that scripts written
before the rename keep working. New code imports :mod:`isobridge.registry`."""

from .registry import *  # noqa: F401,F403
from .registry import __all__, tuned  # noqa: F401
