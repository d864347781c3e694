"""What the audit of a release runs and what its gate allows, by the release's world (docs/dataset.md).

Two audit profiles:

* **pre-3.0 worlds** (``default``, release 1.0, and ``2.0``, releases 2.0 and ``mini``): the gate of
  2.0 (shortcut probes at most 50 %, the summary probe at most 92 % at the reference condition). A
  build of such a world writes the probes of 2.0's audit (:data:`LEGACY_PROBES`) under their 2.0
  names into its data card and manifest (the summary probe is ``ceiling`` there, :data:`LEGACY_NAMES`),
  so a registered 1.0 or 2.0 build keeps its bytes; readers map the old name to the new one
  (:func:`current_name`).
* **every later world** (3.0 on): shortcut probes at most 45 %, the summary probe at most 92 %, and,
  in a world with a commitment time, the commitment probe at most 38 % (docs/design.md section 13).

The cue models the latent ceiling needs (:class:`GlanceModel`, :class:`LeadModel`) and the
commitment time (:class:`CommitModel`) are read from the world's config in one place,
:func:`audit_world`; a world without them gets "not applicable" for the commitment probe and the
latent ceiling.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import schemas
from generator.release.audit.features import SPATIAL

LAYOUT = schemas.layout()
LABELS: tuple[str, ...] = tuple(LAYOUT["labels"])
LEGACY_WORLDS: tuple[str, ...] = ("default", "2.0")
SHORTCUT_PROBES: tuple[str, ...] = ("presence", "position", "speed", "metadata")
LIMITS_2_0: dict[str, float] = {**dict.fromkeys(SHORTCUT_PROBES, 0.50), "summary": 0.92}
LIMITS_3_0: dict[str, float] = {**dict.fromkeys(SHORTCUT_PROBES, 0.45), "summary": 0.92, "commitment": 0.38}
LEGACY_NAMES: dict[str, str] = {"summary": "ceiling"}
"""New probe name -> its name in the files of pre-3.0 builds (data card, manifest) and in their bootstrap seeds."""
GATED_FIGURE: dict[str, str] = {"commitment": "all"}
"""The figure the gate reads of a probe: its ``reference`` entry, or for the commitment probe ``all`` (every
window before commitment: the reference condition alone holds few of them)."""


@dataclass(frozen=True)
class GlanceModel:
    """Glances at the robot (the 3.0 cue model): each person's rate (onsets per second) is Gamma-distributed
    with shape ``shape`` and the class's mean ``means[label]``; a frame (``rate_hz`` per second) holds an
    onset with probability ``1 - exp(-rate / rate_hz)``, independently, from spawn on."""

    shape: float
    means: tuple[float, ...]
    rate_hz: int


@dataclass(frozen=True)
class LeadModel:
    """The anticipatory head: it turns toward a new target a lead before the body acts on it, the lead
    lognormal (median ``median_s``, log-sigma ``log_sigma``) clipped to ``min_s..max_s``."""

    median_s: float
    log_sigma: float
    min_s: float
    max_s: float


@dataclass(frozen=True)
class CommitModel:
    """A commitment time per episode (3.0): at most ``max_s`` seconds after spawn."""

    max_s: float


@dataclass(frozen=True)
class AuditWorld:
    """The audit profile of one world: its name, the gate's limits, its trigger cells and cue models."""

    name: str
    limits: Mapping[str, float]
    legacy: bool
    spatial: tuple[int, ...] = SPATIAL
    commitment: CommitModel | None = None
    glances: GlanceModel | None = None
    lead: LeadModel | None = None
    rate_hz: int = int(LAYOUT["rate_hz"])
    config: Mapping[str, Any] | None = field(default=None, repr=False, compare=False)

    @property
    def cells(self) -> list[str]:
        """The trigger cells of the release: 'spatial-5', ..., 'temporal-9'."""
        return ([f"spatial-{r}" for r in self.spatial]
                + [f"temporal-{t}" for t in (int(t) for t in LAYOUT["triggers"]["temporal"])])


UNNAMED = AuditWorld(name="unknown", limits=LIMITS_2_0, legacy=False)
"""The profile of a folder whose world cannot be named (a release of an unregistered version): 2.0's gate,
no commitment time, the current names."""


def _glances(config: Mapping[str, Any]) -> GlanceModel | None:
    cues, behaviours = config["sensors"]["cues"], config["behaviours"]
    if not cues.get("per_person_glances") or "gaze" not in behaviours:
        return None
    return GlanceModel(shape=float(behaviours["gaze"]["shape"]),
                       means=tuple(float(behaviours[name]["glance_rate_mean"]) for name in LABELS),
                       rate_hz=int(config["rates"]["control_hz"]))


def _lead(config: Mapping[str, Any]) -> LeadModel | None:
    ant = config["sensors"]["cues"].get("anticipation") or {}
    if not ant.get("enabled"):
        return None
    return LeadModel(median_s=float(ant["lead_median_s"]), log_sigma=float(ant["lead_log_sigma"]),
                     min_s=float(ant["lead_min_s"]), max_s=float(ant["lead_max_s"]))


def _commitment(config: Mapping[str, Any]) -> CommitModel | None:
    commit = config["behaviours"].get("commit") or {}
    return CommitModel(max_s=float(commit["time_max_s"])) if commit.get("mode") == "time" else None


def audit_world(name: str, config: Mapping[str, Any], spatial: tuple[int, ...] = SPATIAL) -> AuditWorld:
    """The audit profile of world ``name`` (its validated ``config``; ``spatial``: the release's spatial triggers)."""
    legacy = name in LEGACY_WORLDS
    return AuditWorld(name=name, limits=LIMITS_2_0 if legacy else LIMITS_3_0, legacy=legacy,
                      spatial=tuple(int(r) for r in spatial), commitment=_commitment(config),
                      glances=_glances(config), lead=_lead(config), rate_hz=int(config["rates"]["control_hz"]),
                      config=config)


def legacy_name(probe: str) -> str:
    """The probe's name in pre-3.0 files (``summary`` -> ``ceiling``; the others keep theirs)."""
    return LEGACY_NAMES.get(probe, probe)


def current_name(key: str) -> str:
    """The current name of a probe key read from any release's files (``ceiling`` -> ``summary``)."""
    return {old: new for new, old in LEGACY_NAMES.items()}.get(key, key)
