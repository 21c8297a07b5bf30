"""PARM and PARM*: optimization experts (CasADi + IPOPT) that label any observation on demand.

``Expert(ExpertConfig(variant="parm_star")).solve(obs)`` returns a :class:`Label` with up to
``num_trajs`` trajectories in the environment's 22-number action encoding.
"""

from experts.config import ExpertConfig
from experts.expert import Expert, Label

__all__ = ["Expert", "ExpertConfig", "Label"]
