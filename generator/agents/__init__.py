"""The three SAC behaviour agents: training, evaluation and plots of the shipped policies.

Loading and running a policy is a layer below (:mod:`generator.policy_io`,
:mod:`generator.sampling`), because the recorder needs it too; :func:`load_policies`,
:func:`load_policy` and :func:`world_policy_dir` (``generator/agents/policies/`` for the default
world of release 1.0, ``policies/<world>/`` for a named world such as ``2.0``) are re-exported here.
"""

from __future__ import annotations

from generator.policy_io import POLICY_DIR, load_policies, load_policy, world_policy_dir

__all__ = ["POLICY_DIR", "load_policies", "load_policy", "world_policy_dir"]
