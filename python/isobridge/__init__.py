"""isobridge: a sliding-isolated bridge with hybrid control, as a fast gymnasium environment.

Importing the package registers ``isobridge/SlidingBridge-v1`` (the ``table`` actuator) and
``isobridge/SlidingBridge-v0`` (the same env with the ``slow-loop`` actuator, the former default).
"""

from gymnasium.envs.registration import register, registry

from ._version import __version__
from .controllers import PAPER_Q22, Passive, PaperLaw, paper_gain_kg
from .env import ENV_ID, ENV_IDS
from .motions import Motion, MotionView, artificial, fema, fema_ids, fema_suite, read_at2, read_table, resolve, synthetic
from .params import default_params, make_params
from .simulate import simulate
from .suites import SUITES, suite


def __getattr__(name: str):  # lazy: pandas is only imported when evaluation is used
    if name in ("evaluate", "summary"):
        from . import evaluation

        return getattr(evaluation, name)
    if name == "bench":
        from .benchmark import bench

        return bench
    raise AttributeError(f"module 'isobridge' has no attribute {name!r}")


for _id, _actuator in ENV_IDS.items():
    if _id not in registry:
        register(id=_id, entry_point="isobridge.env:SlidingBridgeEnv", vector_entry_point="isobridge.vector:SlidingBridgeVectorEnv",
                 kwargs={} if _id == ENV_ID else {"actuator": _actuator})

# Ray's env registry too, so that RLlib's remote env runners resolve the plain id (isobridge.rllib).
from .rllib import install_hook as _install_hook  # noqa: E402

_install_hook()

__all__ = [
    "ENV_ID",
    "Motion",
    "MotionView",
    "PAPER_Q22",
    "PaperLaw",
    "Passive",
    "artificial",
    "bench",
    "default_params",
    "evaluate",
    "fema",
    "fema_ids",
    "fema_suite",
    "make_params",
    "paper_gain_kg",
    "read_at2",
    "read_table",
    "resolve",
    "simulate",
    "suite",
    "SUITES",
    "summary",
    "synthetic",
]
