"""The three SAC behaviour agents: training, evaluation and plots of the shipped policies.

Loading and running a policy is a layer below (:mod:`generator.policy_io`,
:mod:`generator.sampling`), because the recorder needs it too; :func:`load_policies` and
:func:`load_policy` are re-exported here.
"""

from __future__ import annotations

from generator.policy_io import POLICY_DIR, load_policies, load_policy

__all__ = ["POLICY_DIR", "load_policies", "load_policy"]
