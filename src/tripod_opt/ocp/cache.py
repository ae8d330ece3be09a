"""Built gait OCPs kept for the life of the process, one per NLP shape.

Building a `GaitOcp` (its NLP, the lifted evaluation plans, IPOPT's nlpsol) costs about as much as a solve.
A study solves many configs that differ only in NLP parameters — objective weights, the ZMP margin — or in
IPOPT's options; `GaitOcp.shape_key` says which configs those are. `problem_for` builds the first of them
and hands the next ones `GaitOcp.with_config` copies of it, which share the NLP and its solvers.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable

from tripod_opt.config.sections import Config
from tripod_opt.model.robot import Robot
from tripod_opt.motion.gait import Gait
from tripod_opt.ocp.problem import GaitOcp

KEEP = 4  # problem shapes kept per process (each holds its NLP, some 10–50 MB at the default grid)

_BUILT: OrderedDict[tuple, GaitOcp] = OrderedDict()


def _key(robot: Robot, gait: Gait, cfg: Config) -> tuple:
    # the robot and gait objects are derived from cfg, but a caller may pass others: they are part of the key
    return GaitOcp.shape_key(cfg), repr(gait), str(robot.urdf_path), robot.model.nq, repr(robot.model.armature)


def problem_for(robot: Robot, gait: Gait, cfg: Config,
                progress: Callable[[str], None] | None = None) -> tuple[GaitOcp, bool]:
    """The problem of `cfg` starting from the baseline, and whether it reused a built one (`progress`: the
    build's stages, `GaitOcp`)."""
    key = _key(robot, gait, cfg)
    built = _BUILT.get(key)
    if built is not None:
        _BUILT.move_to_end(key)
        return built.with_config(cfg), True
    ocp = GaitOcp(robot, gait, cfg, progress=progress)
    _BUILT[key] = ocp
    while len(_BUILT) > KEEP:
        _BUILT.popitem(last=False)
    return ocp, False


def clear() -> None:
    """Forget every built problem (tests; or to free their memory)."""
    _BUILT.clear()
